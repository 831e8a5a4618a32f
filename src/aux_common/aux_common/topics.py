"""
The graph's topics and their types, in one table (pure Python; TOPICS.md describes them).

Node code (``node_util``) takes QoS and subscriptions from it, the bag readers (``bagio``) refuse a
bag that carries one of these names with another type. Names are relative to the node namespace;
'/clock' and '/diagnostics' are absolute by ROS convention.
"""
from __future__ import annotations

# topic -> (type, latched); see TOPICS.md
GRAPH_TOPICS = {
    '/clock': ('rosgraph_msgs/msg/Clock', False),
    'vehicle/state': ('aux_msgs/msg/VehicleState', False),
    'vehicle/external_variables': ('aux_msgs/msg/ExternalVariables', False),
    'gps/fix': ('sensor_msgs/msg/NavSatFix', False),
    'route/profile': ('aux_msgs/msg/RouteProfile', True),
    'plant/state': ('aux_msgs/msg/PlantState', False),
    'plant/external_variables': ('aux_msgs/msg/ExternalVariables', False),
    'controller/command': ('aux_msgs/msg/AuxCommand', False),
    'controller/status': ('aux_msgs/msg/ControllerStatus', False),
    'predictor/prediction': ('aux_msgs/msg/Prediction', False),
    '/diagnostics': ('diagnostic_msgs/msg/DiagnosticArray', False),
}

# QoS by purpose (TOPICS.md): the nodes publish with these (node_util.qos_profile) and the bags record
# them as the topics' offered QoS profiles (bagio), so a bag played back offers what the graph offered.
QOS_PURPOSES = {
    # latest value, late joiners get it (the route map)
    'latched': {'reliable': True, 'latched': True, 'depth': 1},
    # state and commands of a simulation that must be deterministic: reliable with a deep queue (10000
    # samples: about a minute of a lockstep run, so a recorder busy flushing loses nothing)
    'stream': {'reliable': True, 'latched': False, 'depth': 10000},
    # predictions are large (a 600-step horizon is about 30 kB) and come every 10 s of sim time
    'prediction': {'reliable': True, 'latched': False, 'depth': 200},
    'status': {'reliable': True, 'latched': False, 'depth': 100},
}

# topic -> QoS purpose (every graph topic; progress headers of the lockstep pacing are streams)
TOPIC_QOS = {
    '/clock': 'stream', 'vehicle/state': 'stream', 'vehicle/external_variables': 'stream', 'gps/fix': 'stream',
    'route/profile': 'latched', 'plant/state': 'stream', 'plant/external_variables': 'stream',
    'controller/command': 'stream', 'controller/status': 'status', 'predictor/prediction': 'prediction',
    '/diagnostics': 'status',
}


def qualified(topic: str) -> str:
    """The fully qualified name of a graph topic in the root namespace, as bags store it: '/vehicle/state'."""
    return '/' + topic.lstrip('/')


def relative(topic: str) -> str:
    """A bag's topic name as the graph table has it (old bags stored 'vehicle/state', new ones '/vehicle/state')."""
    return topic if topic in GRAPH_TOPICS else topic.lstrip('/')
