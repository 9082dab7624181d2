"""The closed loop in MuJoCo: playing a pattern on the robot and measuring the walk."""
