"""drive-il: imitation learning for autonomous driving, from a privileged planner expert to cheap-sensor students."""

__version__ = "0.1.0"
