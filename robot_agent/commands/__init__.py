"""The robot side's ``sqkf`` sub-commands, one module per job, and the option groups they share."""
