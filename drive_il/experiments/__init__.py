"""Experiments that run learners side by side to show a piece of the theory."""
