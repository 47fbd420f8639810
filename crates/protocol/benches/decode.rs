//! Decoder and encoder throughput. The wire carries 11.5 KB/s (Kobuki) and about 400 B/s
//! (StarGazer); the target is ≥ 200 MB/s for the Kobuki decoder, so decoding never matters.
//!
//! Time is the benchmark thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), so the numbers do not
//! depend on what else a shared machine runs; `APPRENTICE_BENCH_CLOCK=wall` measures wall-clock
//! time instead (also the fallback where the clock is missing).

use apprentice_protocol::kobuki::{
    BaseControl, Command, Feedback, FeedbackDecoder, GyroHeading, Odometry,
};
use apprentice_protocol::stargazer::ReplyDecoder;
use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Instant;

/// On-CPU time of the calling thread in ns (`CLOCK_THREAD_CPUTIME_ID`).
fn thread_cpu_ns() -> Option<u64> {
    if std::env::var_os("APPRENTICE_BENCH_CLOCK").is_some_and(|v| v == "wall") {
        return None;
    }
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec into the valid, exclusively borrowed `ts`.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then(|| ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64)
}

/// A criterion measurement of thread CPU time (falls back to wall time).
struct CpuTime;

impl Measurement for CpuTime {
    type Intermediate = (Option<u64>, Instant);
    type Value = u64;

    fn start(&self) -> Self::Intermediate {
        (thread_cpu_ns(), Instant::now())
    }

    fn end(&self, (cpu, wall): Self::Intermediate) -> u64 {
        match (cpu, thread_cpu_ns()) {
            (Some(a), Some(b)) => b.saturating_sub(a),
            _ => wall.elapsed().as_nanos() as u64,
        }
    }

    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }

    fn zero(&self) -> u64 {
        0
    }

    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }

    fn formatter(&self) -> &dyn ValueFormatter {
        &NsFormatter
    }
}

struct NsFormatter;

impl ValueFormatter for NsFormatter {
    fn scale_values(&self, typical_ns: f64, values: &mut [f64]) -> &'static str {
        let (factor, unit) = match typical_ns {
            t if t < 1e3 => (1.0, "ns"),
            t if t < 1e6 => (1e-3, "µs"),
            t if t < 1e9 => (1e-6, "ms"),
            _ => (1e-9, "s"),
        };
        values.iter_mut().for_each(|v| *v *= factor);
        unit
    }

    fn scale_throughputs(
        &self,
        typical_ns: f64,
        throughput: &Throughput,
        values: &mut [f64],
    ) -> &'static str {
        let (per_iter, units): (f64, [&'static str; 4]) = match *throughput {
            Throughput::Bytes(b) | Throughput::BytesDecimal(b) => {
                (b as f64, ["B/s", "KB/s", "MB/s", "GB/s"])
            }
            Throughput::Elements(e) => (e as f64, ["elem/s", "Kelem/s", "Melem/s", "Gelem/s"]),
            Throughput::Bits(b) => (b as f64, ["b/s", "Kb/s", "Mb/s", "Gb/s"]),
        };
        let typical = per_iter * 1e9 / typical_ns;
        let k = match typical {
            t if t < 1e3 => 0,
            t if t < 1e6 => 1,
            t if t < 1e9 => 2,
            _ => 3,
        };
        let denominator = 1e3f64.powi(k as i32);
        values
            .iter_mut()
            .for_each(|v| *v = per_iter * 1e9 / *v / denominator);
        units[k]
    }

    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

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

fn kobuki(c: &mut Criterion<CpuTime>) {
    let clean = kobuki_stream(10_000);
    let dirty = kobuki_dirty_stream(10_000);
    let mut g = c.benchmark_group("kobuki_decode");
    g.throughput(Throughput::Bytes(clean.len() as u64));
    // 12 bytes is what one read returns at 115200 baud with a 1 ms FTDI latency timer.
    for chunk in [12usize, 32, 4096] {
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

fn stargazer(c: &mut Criterion<CpuTime>) {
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

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(CpuTime);
    targets = kobuki, stargazer
}
criterion_main!(benches);
