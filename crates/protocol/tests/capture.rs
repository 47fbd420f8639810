//! The capture format: recorder → reader round trip, the documented layout, torn and corrupt
//! files, and replay through the daemon's decoders.

mod common;

use apprentice_protocol::capture::{
    CaptureErrorKind, Decoded, Device, HEADER_LEN, MAGIC, Reader, Record, RecordKind, Recorder,
    Replayer,
};
use apprentice_protocol::kobuki::{BaseControl, Command};
use apprentice_protocol::stargazer::Request;
use std::time::Duration;

const MS: Duration = Duration::from_millis(1);

fn sample_capture() -> Vec<u8> {
    let frame = common::real_kobuki_frame();
    let mut r = Recorder::new(Vec::new(), 1_700_000_000_000_000_000).unwrap();
    r.opened(Duration::ZERO, Device::Kobuki, "/dev/kobuki")
        .unwrap();
    r.opened(Duration::ZERO, Device::StarGazer, "/dev/stargazer")
        .unwrap();
    // a frame split over two reads
    r.rx(20 * MS, Device::Kobuki, &frame[..30]).unwrap();
    r.rx(21 * MS, Device::Kobuki, &frame[30..]).unwrap();
    r.tx(
        22 * MS,
        Device::Kobuki,
        Command::BaseControl(BaseControl {
            speed: 100,
            radius: 0,
        })
        .to_frame()
        .as_bytes(),
    )
    .unwrap();
    r.rx(
        25 * MS,
        Device::StarGazer,
        b"~^148|-175.91|+98.74|+7.10|182.39`~*Dead",
    )
    .unwrap();
    r.rx(26 * MS, Device::StarGazer, b"Zone`").unwrap();
    r.tx(
        27 * MS,
        Device::StarGazer,
        Request::CALC_STOP.to_sentence().unwrap().as_bytes(),
    )
    .unwrap();
    // the cable is pulled mid-frame; after the reconnect the tail must not glue onto new bytes
    r.rx(40 * MS, Device::Kobuki, &frame[..50]).unwrap();
    r.closed(41 * MS, Device::Kobuki, "read: EIO").unwrap();
    r.opened(1000 * MS, Device::Kobuki, "/dev/kobuki").unwrap();
    r.rx(1020 * MS, Device::Kobuki, &frame).unwrap();
    assert_eq!(r.records(), 12);
    r.into_inner()
}

fn records(bytes: &[u8]) -> Vec<(Duration, Device, RecordKind, Vec<u8>)> {
    let mut reader = Reader::new(bytes).unwrap();
    let mut out = Vec::new();
    while let Some(Record {
        t,
        device,
        kind,
        data,
    }) = reader.next_record().unwrap()
    {
        out.push((t, device, kind, data.to_vec()));
    }
    out
}

#[test]
fn header_layout_is_as_documented() {
    let bytes = sample_capture();
    assert_eq!(&bytes[..8], &MAGIC);
    assert_eq!(&bytes[..8], b"\x89APCAP\r\n");
    assert_eq!(u16::from_le_bytes([bytes[8], bytes[9]]), 1);
    assert_eq!(u16::from_le_bytes([bytes[10], bytes[11]]), 24);
    assert_eq!(
        u64::from_le_bytes(bytes[12..20].try_into().unwrap()),
        1_700_000_000_000_000_000
    );
    assert_eq!(&bytes[20..24], &[0; 4]);
    // first record: t = 0, Kobuki, opened, "/dev/kobuki"
    let r = &bytes[HEADER_LEN..];
    assert_eq!(&r[..8], &[0; 8]);
    assert_eq!((r[8], r[9]), (1, 2));
    assert_eq!(u16::from_le_bytes([r[10], r[11]]), 11);
    assert_eq!(&r[12..23], b"/dev/kobuki");
    let reader = Reader::new(&bytes[..]).unwrap();
    assert_eq!(reader.header().origin_unix_ns, 1_700_000_000_000_000_000);
}

#[test]
fn records_round_trip() {
    let recs = records(&sample_capture());
    assert_eq!(recs.len(), 12);
    assert_eq!(recs[2].0, 20 * MS);
    assert_eq!((recs[2].1, recs[2].2), (Device::Kobuki, RecordKind::Rx));
    assert_eq!(recs[2].3, common::real_kobuki_frame()[..30].to_vec());
    assert_eq!(recs[9].2, RecordKind::Closed);
    assert_eq!(recs[9].3, b"read: EIO".to_vec());
}

#[test]
fn replay_runs_the_daemon_decoders_and_restarts_them_on_reopen() {
    let bytes = sample_capture();
    let mut reader = Reader::new(&bytes[..]).unwrap();
    let mut replayer = Replayer::new();
    let mut items = Vec::new();
    while let Some(rec) = reader.next_record().unwrap() {
        let (t, device) = (rec.t, rec.device);
        for d in replayer.replay(rec) {
            items.push((t, device, d));
        }
    }
    let kinds: Vec<&str> = items
        .iter()
        .map(|(_, dev, d)| match (dev, d) {
            (_, Decoded::Opened) => "opened",
            (_, Decoded::Closed) => "closed",
            (_, Decoded::Feedback(_)) => "feedback",
            (_, Decoded::Command(_)) => "command",
            (_, Decoded::Reply(_)) => "reply",
            (_, Decoded::Request(_)) => "request",
        })
        .collect();
    assert_eq!(
        kinds,
        vec![
            "opened", "opened", "feedback", "command", "reply", "reply", "request", "closed",
            "opened", "feedback"
        ]
    );
    assert_eq!(
        items[2].0,
        21 * MS,
        "the frame completes with the second read"
    );
    let (rx, tx) = replayer.kobuki_stats();
    assert_eq!((rx.frames, rx.skipped_bytes, tx.frames), (2, 50, 1));
    assert_eq!(replayer.stargazer_stats().0.frames, 2);
}

#[test]
fn a_torn_last_record_is_reported_after_the_intact_ones() {
    let bytes = sample_capture();
    for cut in [
        bytes.len() - 1,
        bytes.len() - 81,
        bytes.len() - 85,
        bytes.len() - 90,
    ] {
        let mut reader = Reader::new(&bytes[..cut]).unwrap();
        let mut n = 0;
        let err = loop {
            match reader.next_record() {
                Ok(Some(_)) => n += 1,
                Ok(None) => panic!("cut at {cut}: a torn record must be reported"),
                Err(e) => break e,
            }
        };
        assert_eq!(n, 11, "cut at {cut}");
        assert!(
            matches!(
                err.kind,
                CaptureErrorKind::Truncated {
                    record: Some(11),
                    ..
                }
            ),
            "{err}"
        );
        let msg = err.to_string();
        assert!(msg.contains("record 11") && msg.contains("byte"), "{msg}");
        assert!(
            reader.next_record().unwrap().is_none(),
            "no records after an error"
        );
    }
}

#[test]
fn bad_files_are_named() {
    assert!(matches!(
        Reader::new(&b"AA55 not a capture"[..]).unwrap_err().kind,
        CaptureErrorKind::NotACapture
    ));
    assert!(matches!(
        Reader::new(&b""[..]).unwrap_err().kind,
        CaptureErrorKind::NotACapture
    ));
    let good = sample_capture();
    assert!(matches!(
        Reader::new(&good[..12]).unwrap_err().kind,
        CaptureErrorKind::Truncated { record: None, .. }
    ));
    let mut v2 = good.clone();
    v2[8] = 2;
    let e = Reader::new(&v2[..]).unwrap_err();
    assert!(matches!(e.kind, CaptureErrorKind::UnsupportedVersion(2)));
    assert!(e.to_string().contains("version 2"));
    // a record whose time goes back
    let mut back = Recorder::new(Vec::new(), 0).unwrap();
    back.rx(5 * MS, Device::Kobuki, b"x").unwrap();
    back.rx(6 * MS, Device::Kobuki, b"y").unwrap();
    let mut bytes = back.into_inner();
    let second = HEADER_LEN + 13;
    bytes[second..second + 8].copy_from_slice(&(MS.as_nanos() as u64).to_le_bytes());
    let mut reader = Reader::new(&bytes[..]).unwrap();
    assert!(reader.next_record().unwrap().is_some());
    let e = reader.next_record().unwrap_err();
    assert!(
        matches!(e.kind, CaptureErrorKind::TimeWentBack { record: 1, .. }),
        "{e}"
    );
    assert_eq!(e.offset, second as u64);
}

#[test]
fn recorder_keeps_time_ordered_and_splits_long_writes() {
    let mut r = Recorder::new(Vec::new(), 0).unwrap();
    r.rx(10 * MS, Device::StarGazer, b"a").unwrap();
    r.rx(5 * MS, Device::StarGazer, b"b").unwrap(); // a clock that stepped back
    r.tx(11 * MS, Device::Kobuki, &vec![7u8; 70_000]).unwrap();
    r.record(12 * MS, Device::Other(9), RecordKind::Other(42), b"future")
        .unwrap();
    let recs = records(&r.into_inner());
    assert_eq!(recs[1].0, 10 * MS);
    assert_eq!((recs[2].3.len(), recs[3].3.len()), (65_535, 4_465));
    assert_eq!(
        (recs[4].1, recs[4].2),
        (Device::Other(9), RecordKind::Other(42))
    );
}

#[test]
fn header_fields_of_a_later_version_are_skipped() {
    let mut bytes = sample_capture();
    bytes[10..12].copy_from_slice(&28u16.to_le_bytes());
    bytes.splice(24..24, [1, 2, 3, 4]);
    assert_eq!(records(&bytes).len(), 12);
}
