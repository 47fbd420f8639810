//! The hot-path operations allocate nothing: a counting global allocator watches this thread
//! while frames are decoded, commands encoded, odometry integrated and the session run.

mod common;

use apprentice_protocol::kobuki::{
    BaseControl, Command, FeedbackDecoder, GpOutput, GyroHeading, Led, Odometry, Sound,
};
use apprentice_protocol::stargazer::{Event, Reply, ReplyDecoder, Request, Session, SessionConfig};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::time::Duration;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    // try_with: the allocator may run while this thread's locals are being torn down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every call is forwarded unchanged to the system allocator; counting touches only a
// thread-local `Cell` and never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn the_counter_sees_allocations() {
    // Guards the guard: a test that could not fail would prove nothing.
    let n = allocations_during(|| {
        let v: Vec<u8> = std::hint::black_box(vec![1, 2, 3]);
        drop(v);
    });
    assert_eq!(n, 1);
}

#[test]
fn kobuki_hot_path_allocates_nothing() {
    // Built before measuring: the stream of 1000 frames with garbage and a torn frame in it.
    let frame = common::real_kobuki_frame();
    let mut stream = Vec::new();
    for k in 0..1000u32 {
        if k.is_multiple_of(100) {
            stream.extend_from_slice(&[0x00, 0xAA, 0x55, 0x4D]);
            stream.extend_from_slice(&frame[..40]);
        }
        stream.extend_from_slice(&frame);
    }
    let mut decoder = FeedbackDecoder::new();
    let mut odometry = Odometry::new();
    let mut gyro = GyroHeading::new();
    let mut out = [0u8; 64];
    let mut frames = 0u32;
    let n = allocations_during(|| {
        for chunk in stream.chunks(64) {
            let mut rest = chunk;
            while let Some(fb) = decoder.poll(&mut rest) {
                frames += 1;
                let heading = fb.inertial.map(|i| gyro.update(i.angle));
                if let Some(b) = fb.basic {
                    odometry.update(b.left_encoder, b.right_encoder, heading);
                }
                let cmd = Command::BaseControl(BaseControl::from_twist(0.3, 0.2));
                std::hint::black_box(cmd.to_frame());
                std::hint::black_box(cmd.encode(&mut out).unwrap());
                std::hint::black_box(
                    Command::GpOutput(GpOutput::default().with_led1(Led::Green)).to_frame(),
                );
                std::hint::black_box(Command::Sound(Sound::from_hz(440.0, 20)).to_frame());
            }
        }
        while decoder.finish().is_some() {}
    });
    assert_eq!(frames, 1000);
    assert_eq!(n, 0, "allocations on the Kobuki hot path");
}

#[test]
fn stargazer_hot_path_allocates_nothing() {
    let stream: Vec<u8> = common::stargazer_vectors()
        .concat()
        .repeat(100)
        .into_bytes();
    let acks = [
        Reply::ack(apprentice_protocol::stargazer::names::CALC_STOP, None),
        Reply::ack(apprentice_protocol::stargazer::names::CALC_START, None),
    ];
    let mut decoder = ReplyDecoder::new();
    let mut session = Session::new(SessionConfig::default());
    let mut replies = 0u32;
    let mut results = 0u32;
    let mut buf = [0u8; 128];
    let n = allocations_during(|| {
        session.start(&[]).unwrap();
        let mut now = Duration::ZERO;
        let mut ack = 0;
        while session.outstanding().is_some() || session.queued() > 0 {
            session.handle_timeout(now);
            std::hint::black_box(session.poll_transmit(now));
            if session.state() == apprentice_protocol::stargazer::SessionState::AwaitingAck {
                session.handle_reply(&acks[ack], now);
                ack += 1;
            }
            now += Duration::from_millis(10);
        }
        for chunk in stream.chunks(16) {
            let mut rest = chunk;
            while let Some(r) = decoder.poll(&mut rest) {
                replies += 1;
                if let Some(Event::Result(_)) = session.handle_reply(&r, now) {
                    results += 1;
                }
                std::hint::black_box(r.encode(&mut buf).unwrap());
            }
        }
        std::hint::black_box(Request::CALC_STOP.to_sentence().unwrap());
    });
    assert!(session.is_running());
    assert_eq!(replies, 1400);
    assert_eq!(
        results, 1100,
        "9 poses, a DeadZone and a MAPID message per cycle pass while running"
    );
    assert_eq!(n, 0, "allocations on the StarGazer hot path");
}
