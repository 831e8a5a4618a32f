# Command to the electrically driven auxiliaries, normalised as the paper's u1, u2, u3.

std_msgs/Header header
float64 pump_speed                # [-] u1: water pump speed, 0..1 of its maximum
float64 fan_speed                 # [-] u2: cooling fan speed, 0..1 of its maximum
float64 generator_power           # [-] u3: generator electrical power, 0..1 of its maximum
string mode                       # what produced it: "optimal", "rule_based", "traditional", "fallback", ...
