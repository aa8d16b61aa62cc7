"""Low-level control (thesis §2.7.2, §6.5): differential-drive kinematics, the position
controller of Siegwart & Nourbakhsh, and hybrid force/position control for pushing."""
