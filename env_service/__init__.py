"""The environment / synchronisation service (the thesis's ``envServer``): the robot registry,
the readiness barrier and the global reward over a world backend, served over a transport as
envServerInterface, with the step and round events published."""
