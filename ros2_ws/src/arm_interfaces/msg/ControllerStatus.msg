# State of the swing-up controller, published on each mode transition and at a fixed rate.
std_msgs/Header header
string controller          # registered controller name, e.g. "lai2011"
string mode                # "posture" (Sigma11), "pumping" (Sigma12), "balance" (Sigma2), or controller-specific
string last_transition     # condition that fired the last mode change, "" before the first one
float64 energy             # E, Lai 2011 eq. (2) (J)
float64 energy_error       # E - E0, E0 from Lai 2011 eq. (5) (J)
float64 v1                 # Lai 2011 eq. (11)
float64 v2                 # Lai 2011 eq. (15)
bool[] saturated           # per active joint: the last command was clipped at its torque limit
float64 compute_time       # wall time spent computing the last command (s)
