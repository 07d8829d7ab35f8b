"""Scenarios (one YAML file per paper example) and their gain-design recipes."""
