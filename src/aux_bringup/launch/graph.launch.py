"""
Start the whole graph on a full ROS 2 Jazzy install (launch is not on PyPI, so not runnable here).

    ros2 launch aux_bringup graph.launch.py bag:=bags/koblenz_trier controller:=optimal predictor:=oracle

As `ros2 run aux_bringup run_graph` does it: the predictor defaults to oracle; the recorder replaces
an earlier results bag (--overwrite); the player waits until the plant, the predictor and the
recorder subscribe to vehicle/state, plays the bag at `rate` (real time: 1.0) and, when it ends,
the launch shuts down (the recorder closes its bag on the shutdown's SIGINT). The plant's drive
variant follows the controller (aux_controller.factory.drive_variant).
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# vehicle/state subscribers the player waits for: plant, predictor, recorder
VEHICLE_STATE_SUBSCRIBERS = 3


def _nodes(context):
    from aux_controller.factory import drive_variant, load_settings
    # the predictor's horizon: the controller's, with its look-ahead (terminal_soc_value lookahead; doc/controller.md 4)
    horizon_s = float(load_settings(None).problem.prediction_horizon_s)
    bag = LaunchConfiguration('bag')
    controller = LaunchConfiguration('controller').perform(context)
    rate = LaunchConfiguration('rate')
    sim_time = {'use_sim_time': True}
    player = Node(package='aux_bringup', executable='play', name='player',
                  arguments=[bag, '--rate', rate, '--wait-topics', 'vehicle/state',
                             '--wait-subscribers', str(VEHICLE_STATE_SUBSCRIBERS)])
    return [
        Node(package='aux_plant', executable='plant', name='plant',
             parameters=[sim_time, {'drive_variant': drive_variant(controller)}]),
        Node(package='aux_predictor', executable='predictor', name='predictor',
             parameters=[sim_time, {'mode': LaunchConfiguration('predictor'), 'road_bag': bag,
                                    'horizon_s': horizon_s}]),
        Node(package='aux_controller', executable='controller', name='controller',
             parameters=[sim_time, {'controller': controller}]),
        Node(package='aux_bringup', executable='record', name='recorder',
             arguments=['--output', LaunchConfiguration('output'), '--overwrite'], parameters=[sim_time]),
        player,
        RegisterEventHandler(OnProcessExit(target_action=player,
                                           on_exit=[Shutdown(reason='the player reached the end of the bag')])),
    ]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('bag', description='road bag directory'),
        DeclareLaunchArgument('controller', default_value='optimal',
                              description='optimal | rule_based | traditional'),
        DeclareLaunchArgument('predictor', default_value='oracle', description='oracle | map (as run_graph)'),
        DeclareLaunchArgument('rate', default_value='1.0', description='playback rate over real time'),
        DeclareLaunchArgument('output', default_value='results/launch', description='results bag directory'),
        OpaqueFunction(function=_nodes),
    ])
