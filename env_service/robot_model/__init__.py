"""The robot's lower levels of Fig 2.1, the model that both sides run: the env's physics
world simulates robots with it, and a Pioneer body drives by its control law. It stands
below the robot agent (which decides the pushes) so that the env needs nothing above it."""
