//! Decoder and encoder throughput. The wire carries 11.5 KB/s (Kobuki) and about 400 B/s
//! (StarGazer); the target is ≥ 200 MB/s for the Kobuki decoder, so decoding never matters.

use apprentice_protocol::kobuki::{
    BaseControl, Command, Feedback, FeedbackDecoder, GyroHeading, Odometry,
};
use apprentice_protocol::stargazer::ReplyDecoder;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

fn real_frame() -> Vec<u8> {
    include_str!("../tests/vectors/kobuki-real-frame.hex")
        .split_whitespace()
        .map(|h| u8::from_str_radix(h, 16).unwrap())
        .collect()
}

fn kobuki_stream(frames: usize) -> Vec<u8> {
    real_frame().repeat(frames)
}

/// Every other frame preceded by garbage full of false headers and a cut frame.
fn kobuki_dirty_stream(frames: usize) -> Vec<u8> {
    let f = real_frame();
    let mut s = Vec::new();
    for k in 0..frames {
        if k.is_multiple_of(2) {
            s.extend_from_slice(&[0x00, 0xAA, 0x13, 0xAA, 0x55, 0x02, 0x7F]);
            s.extend_from_slice(&f[..(k * 7) % 80 + 1]);
        }
        s.extend_from_slice(&f);
    }
    s
}

fn decode_all(stream: &[u8], chunk: usize) -> usize {
    let mut d = FeedbackDecoder::new();
    let mut n = 0;
    for c in stream.chunks(chunk) {
        let mut rest = c;
        while let Some(fb) = d.poll(&mut rest) {
            black_box(&fb);
            n += 1;
        }
    }
    n
}

fn kobuki(c: &mut Criterion) {
    let clean = kobuki_stream(10_000);
    let dirty = kobuki_dirty_stream(10_000);
    let mut g = c.benchmark_group("kobuki_decode");
    g.throughput(Throughput::Bytes(clean.len() as u64));
    for chunk in [32usize, 4096] {
        g.bench_function(format!("clean_chunks_{chunk}"), |b| {
            b.iter(|| decode_all(black_box(&clean), chunk))
        });
    }
    g.throughput(Throughput::Bytes(dirty.len() as u64));
    g.bench_function("garbage_and_cut_frames_chunks_4096", |b| {
        b.iter(|| decode_all(black_box(&dirty), 4096))
    });
    g.finish();

    let mut d = FeedbackDecoder::new();
    let fb: Feedback = d.feed(&real_frame()).next().unwrap();
    let mut g = c.benchmark_group("kobuki_encode");
    g.throughput(Throughput::Elements(1));
    let mut buf = [0u8; 300];
    g.bench_function("feedback_frame", |b| {
        b.iter(|| black_box(&fb).encode(&mut buf).unwrap())
    });
    g.bench_function("base_control_from_twist", |b| {
        b.iter(|| {
            Command::BaseControl(BaseControl::from_twist(black_box(0.3), black_box(0.4))).to_frame()
        })
    });
    g.finish();

    let mut g = c.benchmark_group("kobuki_odometry");
    g.throughput(Throughput::Elements(1));
    g.bench_function("encoder_and_gyro_update", |b| {
        let mut odo = Odometry::new();
        let mut gyro = GyroHeading::new();
        let mut t = 0u16;
        b.iter(|| {
            t = t.wrapping_add(17);
            let h = gyro.update(black_box(t as i16));
            odo.update(black_box(t), black_box(t.wrapping_add(3)), Some(h))
        })
    });
    g.finish();
}

fn stargazer(c: &mut Criterion) {
    let stream = include_str!("../tests/vectors/stargazer-frames.txt")
        .replace('\n', "")
        .repeat(1000)
        .into_bytes();
    let mut g = c.benchmark_group("stargazer_decode");
    g.throughput(Throughput::Bytes(stream.len() as u64));
    g.bench_function("vector_mix_chunks_4096", |b| {
        b.iter(|| {
            let mut d = ReplyDecoder::new();
            let mut n = 0;
            for ch in black_box(&stream).chunks(4096) {
                n += d.feed(ch).count();
            }
            n
        })
    });
    g.finish();
}

criterion_group!(benches, kobuki, stargazer);
criterion_main!(benches);
