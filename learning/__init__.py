"""How the robots learn and decide (thesis Chapters 3–4, §2.5): the learners and the Kalman
reward filters, the planner and the arbitrator above them, the compiled trainer, and the
experiments that reproduce the thesis's figures, with their sub-commands."""
