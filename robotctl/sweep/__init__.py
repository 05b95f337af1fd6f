"""Sweeps: many samples of a spec's variations, every controller on each."""
