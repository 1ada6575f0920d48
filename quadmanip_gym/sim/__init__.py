"""The simulated robot: its model (HyQ + Gen3), MuJoCo, the plant between controller and simulator, the closed loop, its events and the pushes."""
