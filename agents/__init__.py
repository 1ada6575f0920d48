"""Stable-Baselines3 tuners over the quadmanip-gym environments."""
