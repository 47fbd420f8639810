//! Diagnostics and control over iceoryx2 shared memory: payload types and services.
