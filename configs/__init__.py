"""Default configuration files (YAML), shipped as package data."""
