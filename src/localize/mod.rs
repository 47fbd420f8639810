//! Localisation: StarGazer frames and odometry fused into a robot pose in the arena frame.
