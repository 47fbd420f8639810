//! The capture reader and replayer on arbitrary files (half of the inputs get a valid header):
//! never panics, and a file that reads to a clean end is consumed exactly.
#![no_main]

use apprentice_protocol::capture::{HEADER_LEN, RECORD_HEADER_LEN, Reader, Replayer, format};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: &[u8]| {
    let Some((&first, rest)) = input.split_first() else {
        return;
    };
    let mut data = Vec::new();
    if first & 1 == 1 {
        data.extend_from_slice(&format::encode_header(0));
    }
    data.extend_from_slice(rest);
    let Ok(mut reader) = Reader::new(&data[..]) else {
        return;
    };
    let mut replayer = Replayer::new();
    let mut consumed = HEADER_LEN;
    loop {
        match reader.next_record() {
            Ok(Some(rec)) => {
                consumed += RECORD_HEADER_LEN + rec.data.len();
                for _ in replayer.replay(rec) {}
            }
            Ok(None) => {
                if first & 1 == 1 {
                    assert_eq!(consumed, data.len());
                }
                break;
            }
            Err(e) => {
                let _ = e.to_string();
                break;
            }
        }
    }
    for _ in replayer.finish() {}
});
