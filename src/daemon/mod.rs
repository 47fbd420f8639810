//! The daemon shell: serial ports, threads, clock, persistence, systemd and iceoryx2.
