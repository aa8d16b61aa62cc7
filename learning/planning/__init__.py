"""The local planner (thesis §2.4–2.5): the navigation potential function and its
gradient descent, and the local-minimum detector the arbitrator uses."""
