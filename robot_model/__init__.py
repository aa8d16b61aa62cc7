"""The robot's lower levels of Fig 2.1: behaviours (§2.6) and the control law (§2.7, §6.5),
what a robot does with a push on any body. The pymunk world simulates robots with it and a
Pioneer body drives by it, as ros2_control's controllers run in both a simulator and on
hardware. It needs only numpy."""
