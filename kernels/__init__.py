"""Compiled maths that the world and the learners share (numba): the explicit-state PRNG that
every process can draw the same numbers from, and the plane geometry of the box frame and of
detection. Nothing here knows the wire, the network or a process."""
