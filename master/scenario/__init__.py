"""Scenarios: the data model (:mod:`.spec`), reading and checking files (:mod:`.load`) and
the one resolver from a scenario to model and FMU parameters (:mod:`.resolve`)."""
