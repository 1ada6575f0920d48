"""quadmanip-gym: whole-body impedance control of HyQ + Kinova Gen3 in MuJoCo."""
