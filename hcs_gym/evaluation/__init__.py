"""Skill criteria and stability profiles for any SB3-style policy."""
