"""Baselines for fm2gym: SB3 training and evaluation, behaviour cloning."""
