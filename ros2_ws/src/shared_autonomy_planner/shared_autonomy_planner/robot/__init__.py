"""Robot kinematics on Pinocchio, driven by a URDF and configuration only."""
