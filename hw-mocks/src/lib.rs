//! Simulated robot hardware for running and testing apprentice without a robot.
