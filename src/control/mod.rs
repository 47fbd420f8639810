//! The pure control cores: the mode machine and the motion executor (time is an input).
