"""The robot agent service (the thesis's ``robot`` thread and ``robotServer``): one process per
robot that serves robotServerInterface, registers with the env, plays the step protocol with
its learner, and carries its pushes out through a body, simulated or a Pioneer."""
