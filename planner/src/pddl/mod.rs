//! PDDL front end (in progress).
