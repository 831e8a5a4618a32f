"""run_graph's environment: a private domain on this machine, the graph's Fast DDS profile unless the user names one."""
import pathlib
import xml.etree.ElementTree as ET

from aux_bringup.graph import graph_env

NS = {'dds': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_the_graph_gets_its_profile_with_a_quarter_second_announcement_period():
    env = graph_env(17, {'PATH': '/bin'})
    assert env['ROS_DOMAIN_ID'] == '17' and env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['PATH'] == '/bin'
    profile = pathlib.Path(env['FASTRTPS_DEFAULT_PROFILES_FILE'])
    participant = ET.parse(profile).getroot().find('dds:profiles/dds:participant', NS)
    assert participant.get('is_default_profile') == 'true'
    period = participant.find('dds:rtps/dds:builtin/dds:discovery_config/dds:leaseAnnouncement', NS)
    assert int(period.find('dds:sec', NS).text) + int(period.find('dds:nanosec', NS).text) / 1e9 == 0.25


def test_a_profile_the_user_names_is_kept():
    for name in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE'):
        env = graph_env(3, {name: '/home/me/dds.xml'})
        assert env[name] == '/home/me/dds.xml'
        assert [k for k in env if k.endswith('_DEFAULT_PROFILES_FILE')] == [name]
