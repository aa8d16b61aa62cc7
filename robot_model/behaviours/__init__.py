"""The behaviour layer (thesis §2.6): stimulus–response behaviours with gains, composite
behaviours with competitive and cooperative operators, and the group-behaviour FSA of
coordinated transport (Fig 2.9/2.10), declared as data."""
