"""The rtNEAT core: the loop (`core`), speciation, schedules, and the state's edge (`state`)."""
