# A route as the digital map holds it: distance-indexed, each row holding until the next.
# Published latched (RELIABLE, TRANSIENT_LOCAL, depth 1).

std_msgs/Header header
string name                       # route name, e.g. "koblenz_trier"
float64[] distance_m              # [m] distance along the route, strictly increasing, from 0
float64[] altitude_m              # [m] altitude above sea level
float64[] grade                   # [-] grade rise over run, positive uphill
float64[] speed_limit_mps         # [m/s] speed limit for the truck
float64[] stop_duration_s         # [s] stop time at this point (0 for none)
float64[] latitude_deg            # [deg] WGS84 latitude (empty when the route has no coordinates)
float64[] longitude_deg           # [deg] WGS84 longitude (empty when the route has no coordinates)
