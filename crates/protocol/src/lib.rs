//! Pure protocol code: bytes in, frames out; commands in, bytes out. No I/O, no clock, no
//! allocation per frame, so the same code decodes a live port, a replayed capture and fuzz input.
