//! Configuration: one TOML file, validated at start.
