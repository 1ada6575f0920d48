"""The Gymnasium environments: the env, its observation/action layout, sampling, episodes, reward and the baseline policies."""
