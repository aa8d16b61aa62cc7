"""The box-pushing world of thesis Chapter 3: its configuration, the box response and the
reward, seeded layouts, the kinematic and the pymunk worlds, the 13-bit state a robot
perceives, a top-down picture of it, and the PettingZoo and Gymnasium environments over it.
It knows no transport: the env service serves it, the trainer and the leader's planner run it."""
