"""Policies that drive in hcs_gym: the HCS cascade agent, scripted drivers and baselines."""
