# Outcome of the latest control update.

std_msgs/Header header
string controller                 # "optimal", "rule_based", "traditional"
string solver                     # "pmp", "nlp/fatrop", "nlp/ipopt", ... (empty for non-optimising controllers)
string status                     # solver's return status text
bool solved                       # true when this message reports a solve made at its stamp
bool success                      # true when the last solve produced a usable plan
int32 iterations                  # [-] solver iterations of the last solve
float64 solve_time_s              # [s] wall time of the last solve
float64 predicted_cost_j          # [J] predicted generator energy while fuel is injected over the horizon
bool fallback_active              # true when the rule-based fallback drives the command
string fallback_reason            # why (empty when not)
