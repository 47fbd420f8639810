//! `apprentice sim`: the real daemon against simulated hardware, with a scripted operator.
