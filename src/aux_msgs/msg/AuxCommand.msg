# Command to the electrically driven auxiliaries, normalised as the paper's u1, u2, u3.

std_msgs/Header header
float64 pump_speed                # [-] u1: water pump speed, 0..1 of its maximum
float64 fan_speed                 # [-] u2: cooling fan speed, 0..1 of its maximum
float64 generator_power           # [-] u3: generator electrical power, 0..1 of its maximum
string mode                       # what produced it: "optimal", "rule_based", "traditional", "fallback", ...

# The plan ahead, so that a lost command is bridged by what the controller meant for that time
# (within the plant's command timeout), instead of holding the previous value. The plan is the
# optimiser's: the guard band near the coolant limits acts on the measured state, so element 0 can
# differ from pump_speed/fan_speed when the band is active; the plant's bridging applies the plan as is.
float64 plan_step_s               # [s] grid step of the plan arrays; 0 when there is no plan (rule-based)
float64[] plan_pump_speed         # [-] u1 planned for stamp + i * plan_step_s
float64[] plan_fan_speed          # [-] u2, same grid
float64[] plan_generator_power    # [-] u3, same grid
