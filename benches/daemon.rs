//! The daemon's real-time figures (`cargo bench --bench daemon`):
//!
//! - **feedback → command latency** over a pseudo-terminal: the bench writes a Kobuki feedback
//!   frame to the master side, the running daemon (in-process, its real tokio-serial control
//!   thread on the slave) answers with a Base Control frame; criterion times the round trip,
//!   and a paced run reports p50/p99/max;
//! - **control-period jitter** while a 30×30 demonstration is learned: frames on an absolute
//!   20 ms schedule, |interval between commands − 20 ms|, p50/p99/max, while a learner thread in
//!   the same process learns a 30×30 route (what the daemon's learner thread does after teaching);
//! - **CPU and memory while driving**: the built `apprentice run` binary drives a learned route
//!   against hw-mocks devices in real time; its CPU time (`/proc/<pid>/stat`) over 10 s of
//!   driving, as % of one core, and its resident memory (`VmRSS`, `VmHWM`).
//!
//! The paced figures are printed and written to `target/criterion/daemon-figures.txt`.

use std::fs::File;
use std::io::{Read, Write};
use std::ops::ControlFlow;
use std::os::fd::{FromRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};

use apprentice::config::Config;
use apprentice::daemon::{Daemon, DaemonOptions, MonotonicClock};
use apprentice::diag::{ClientNode, IpcSettings, Mode, Request};
use apprentice::kobuki::{BasicSensor, Command, CommandDecoder, Feedback};
use apprentice::learn::grid::{Arena, Cell as LearnCell, Grid as LearnGrid};
use apprentice::learn::learn::{LearnOptions, learn};
use apprentice::learn::route::Route;

/// A raw pseudo-terminal; the slave stays open here too (as hw-mocks does) so the master never
/// reads EIO while the daemon reopens it.
struct Pty {
    master: File,
    _slave: OwnedFd,
    path: PathBuf,
}

fn raw(fd: i32) {
    // SAFETY: tcgetattr/tcsetattr on an open descriptor with an initialised struct.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        assert_eq!(libc::tcgetattr(fd, &mut t), 0);
        libc::cfmakeraw(&mut t);
        t.c_cflag |= libc::CLOCAL | libc::CREAD;
        libc::cfsetspeed(&mut t, libc::B115200);
        assert_eq!(libc::tcsetattr(fd, libc::TCSANOW, &t), 0);
    }
}

impl Pty {
    fn open(dir: &Path, name: &str) -> Pty {
        let (mut m, mut s) = (0, 0);
        // SAFETY: openpty writes two descriptors; name, termios and winsize are optional.
        let rc = unsafe {
            libc::openpty(
                &mut m,
                &mut s,
                std::ptr::null_mut(),
                std::ptr::null(),
                std::ptr::null(),
            )
        };
        assert_eq!(rc, 0);
        raw(m);
        raw(s);
        // SAFETY: ttyname on the open slave; the string is copied at once.
        let tty = unsafe { std::ffi::CStr::from_ptr(libc::ttyname(s)) }
            .to_string_lossy()
            .into_owned();
        let path = dir.join(name);
        let _ = std::fs::remove_file(&path);
        std::os::unix::fs::symlink(&tty, &path).unwrap();
        // SAFETY: both descriptors were just opened and are owned here.
        unsafe {
            Pty {
                master: File::from_raw_fd(m),
                _slave: OwnedFd::from_raw_fd(s),
                path,
            }
        }
    }
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("apprentice-bench-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn config(kobuki: &Path, stargazer: &Path, state: &Path, ipc: IpcSettings) -> Config {
    let mut c = Config::default();
    (c.arena.xmin, c.arena.ymin, c.arena.xmax, c.arena.ymax) = (0.0, 0.0, 5.0, 5.0);
    (c.grid.nx, c.grid.ny) = (10, 10);
    c.kobuki.port = kobuki.to_path_buf();
    c.stargazer.port = stargazer.to_path_buf();
    c.state.dir = state.to_path_buf();
    c.ipc = ipc;
    c.logging.level = "error".into();
    c
}

/// The daemon in-process on two bare ptys (no StarGazer traffic: the Kobuki path only).
struct PtyDaemon {
    kobuki: Pty,
    _stargazer: Pty,
    daemon: Option<Daemon>,
    ipc: IpcSettings,
    dir: PathBuf,
    frame: Feedback,
    decoder: CommandDecoder,
    buf: [u8; 256],
}

impl PtyDaemon {
    fn start(tag: &str) -> PtyDaemon {
        let dir = temp_dir(tag);
        let kobuki = Pty::open(&dir, "kobuki");
        let stargazer = Pty::open(&dir, "stargazer");
        let ipc = IpcSettings::isolated(tag);
        let c = config(
            &kobuki.path,
            &stargazer.path,
            &dir.join("state"),
            ipc.clone(),
        );
        let mut opts = DaemonOptions::new(c, Arc::new(MonotonicClock::new()));
        // SCHED_FIFO and mlockall as on the robot, with APPRENTICE_BENCH_FIFO=1.
        opts.realtime = std::env::var_os("APPRENTICE_BENCH_FIFO").is_some_and(|v| v == "1");
        let daemon = Daemon::start(opts).unwrap();
        // The control thread opens the ports at once.
        std::thread::sleep(Duration::from_millis(300));
        let mut d = PtyDaemon {
            kobuki,
            _stargazer: stargazer,
            daemon: Some(daemon),
            ipc,
            dir,
            frame: Feedback {
                basic: Some(BasicSensor::default()),
                ..Feedback::default()
            },
            decoder: CommandDecoder::new(),
            buf: [0; 256],
        };
        for _ in 0..20 {
            d.exchange();
        }
        d
    }

    /// Writes one feedback frame and waits for the Base Control answering it; returns the
    /// round-trip time.
    fn exchange(&mut self) -> Duration {
        if let Some(b) = &mut self.frame.basic {
            b.timestamp_ms = b.timestamp_ms.wrapping_add(20);
        }
        let frame = self.frame.to_frame().unwrap();
        let t0 = Instant::now();
        self.kobuki.master.write_all(frame.as_bytes()).unwrap();
        loop {
            let n = self.kobuki.master.read(&mut self.buf).unwrap();
            let mut rest = &self.buf[..n];
            while let Some(c) = self.decoder.poll(&mut rest) {
                if matches!(c, Command::BaseControl(_)) {
                    return t0.elapsed();
                }
            }
        }
    }
}

impl Drop for PtyDaemon {
    fn drop(&mut self) {
        if let Some(d) = self.daemon.take() {
            d.request_stop();
            let _ = d.join();
        }
        // The daemon's nodes are gone: the domain's node counter goes too.
        let _ = self.ipc.remove_isolated_leftovers();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn percentiles(mut v: Vec<Duration>) -> (f64, f64, f64) {
    v.sort();
    let us = |d: Duration| d.as_secs_f64() * 1e6;
    let p = |q: f64| us(v[((v.len() - 1) as f64 * q).round() as usize]);
    (p(0.5), p(0.99), us(*v.last().unwrap()))
}

/// Prints a figure (with the machine's load average: this machine is shared) and appends it
/// to `target/criterion/daemon-figures.txt`.
fn record(line: String) {
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let load = load.split_whitespace().next().unwrap_or("?");
    let line = format!("{line} [load {load}]");
    println!("{line}");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/criterion/daemon-figures.txt");
    if let Some(dir) = path.parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    if let Ok(mut f) = File::options().create(true).append(true).open(path) {
        let _ = writeln!(f, "{line}");
    }
}

/// The bench thread plays the Kobuki, whose frames come from hardware on its own clock: it
/// runs SCHED_FIFO above the daemon's control thread where the system allows it, so what is
/// measured is the daemon, not the bench's own wake-ups on a busy machine.
struct AsTheBase {
    fifo: bool,
}

impl AsTheBase {
    /// Only with `APPRENTICE_BENCH_FIFO=1`: on a loaded machine the pseudo-terminal's data is
    /// moved by kernel workers at normal priority, and FIFO threads waiting on it measure that.
    fn new() -> AsTheBase {
        let wanted = std::env::var_os("APPRENTICE_BENCH_FIFO").is_some_and(|v| v == "1");
        let fifo = wanted
            && apprentice::daemon::realtime::set_fifo(
                apprentice::daemon::realtime::CONTROL_PRIORITY + 1,
            )
            .is_ok();
        AsTheBase { fifo }
    }

    fn note(&self) -> &'static str {
        if self.fifo {
            "bench and control thread SCHED_FIFO"
        } else {
            "normal priority"
        }
    }
}

impl Drop for AsTheBase {
    fn drop(&mut self) {
        if self.fifo {
            // SAFETY: back to the normal policy for this thread (children inherit it).
            unsafe {
                let p = libc::sched_param { sched_priority: 0 };
                libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_OTHER, &p);
            }
        }
    }
}

fn latency(c: &mut Criterion) {
    let mut d = PtyDaemon::start("lat");
    // After the daemon's threads are started: they must not inherit the policy.
    let base = AsTheBase::new();
    c.bench_function("feedback → Base Control over a pty (round trip)", |b| {
        b.iter_custom(|n| (0..n).map(|_| d.exchange()).sum())
    });
    // Paced like the base (but 5 ms apart, to keep the run short): the distribution.
    let mut v = Vec::with_capacity(2000);
    for _ in 0..2000 {
        v.push(d.exchange());
        std::thread::sleep(Duration::from_millis(5));
    }
    let (p50, p99, max) = percentiles(v);
    record(format!(
        "feedback→command latency over a pty, 2000 frames ({}): p50 {p50:.0} µs, p99 {p99:.0} µs, max {max:.0} µs",
        base.note()
    ));
}

/// A 30×30 route (an L along row 1 and up the east column, 58 cells) learned over and over
/// until `stop`, with the options the daemon learns with (one thread, no polling helper: the
/// daemon's learner thread is what competes with its control thread on the robot).
fn learn_30x30_until(stop: Arc<AtomicBool>) -> std::thread::JoinHandle<(u32, Duration)> {
    let opts = apprentice::daemon::setup::learn_options(&Config::default());
    std::thread::spawn(move || {
        let grid = LearnGrid::new(
            30,
            30,
            Arena {
                xmin: 0.0,
                ymin: 0.0,
                xmax: 15.0,
                ymax: 15.0,
            },
        )
        .unwrap();
        let cells = apprentice::learn::synth::l_route(&grid);
        let route = Route::new(&grid, cells).unwrap();
        let (mut runs, mut took) = (0, Duration::ZERO);
        while !stop.load(Ordering::Relaxed) {
            let t = Instant::now();
            let s = stop.clone();
            let r = learn(&grid, &route, &opts, &mut |_| {
                if s.load(Ordering::Relaxed) {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            });
            if r.is_ok() {
                runs += 1;
                took = t.elapsed();
            }
        }
        (runs, took)
    })
}

fn jitter(_c: &mut Criterion) {
    let mut d = PtyDaemon::start("jit");
    let stop = Arc::new(AtomicBool::new(false));
    let learner = learn_30x30_until(stop.clone());
    let base = AsTheBase::new();
    let period = Duration::from_millis(20);
    let start = Instant::now() + period;
    let mut latencies = Vec::with_capacity(500);
    for i in 0..500u32 {
        let due = start + period * i;
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        latencies.push(d.exchange());
    }
    stop.store(true, Ordering::Relaxed);
    let (runs, took) = learner.join().unwrap();
    // The base's frames come on its own clock, exactly every 20 ms; the daemon's command
    // period then deviates from 20 ms by the change of its response time from one frame to the
    // next. (Measured this way, the bench's own wake-up jitter does not count.)
    let dev: Vec<Duration> = latencies.windows(2).map(|w| w[1].abs_diff(w[0])).collect();
    let (l50, l99, lmax) = percentiles(latencies);
    let (p50, p99, max) = percentiles(dev);
    record(format!(
        "while learning a 30×30 route ({runs} runs finished, {:.0} ms each), 500 frames at 20 ms ({}): \
         control-period jitter p50 {p50:.0} µs, p99 {p99:.0} µs, max {max:.0} µs; \
         feedback→command latency p50 {l50:.0} µs, p99 {l99:.0} µs, max {lmax:.0} µs",
        took.as_secs_f64() * 1e3,
        base.note()
    ));
}

/// `utime + stime` of a process, in clock ticks.
fn cpu_ticks(pid: u32) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    // Fields after the command name (which may hold spaces) in parentheses.
    let rest = &s[s.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    f[11].parse::<u64>().unwrap() + f[12].parse::<u64>().unwrap()
}

fn status_kb(pid: u32, key: &str) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    s.lines()
        .find_map(|l| l.strip_prefix(key))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap()
}

fn driving_cpu_and_memory(_c: &mut Criterion) {
    use hw_mocks::{Grid, Pose, Simulation, StarGazerConfig, TimeMode};
    let dir = temp_dir("drive");
    let state = dir.join("state");
    std::fs::create_dir_all(&state).unwrap();
    // The model of the tests' L route (1,1) → (4,1) → (4,4), learned here.
    let lgrid = LearnGrid::new(
        10,
        10,
        Arena {
            xmin: 0.0,
            ymin: 0.0,
            xmax: 5.0,
            ymax: 5.0,
        },
    )
    .unwrap();
    let cells = [(1, 1), (2, 1), (3, 1), (4, 1), (4, 2), (4, 3), (4, 4)]
        .map(|(c, r)| LearnCell::new(c, r))
        .to_vec();
    let route = Route::new(&lgrid, cells).unwrap();
    let learned = learn(&lgrid, &route, &LearnOptions::default(), &mut |_| {
        ControlFlow::Continue(())
    })
    .unwrap();
    learned.model.save(&state.join("model.json")).unwrap();

    let grid = Grid::new(0.0, 0.0, 5.0, 5.0, 10, 10).unwrap();
    let sg = StarGazerConfig {
        landmarks: StarGazerConfig::landmark_lattice(&grid, 1.25, 2.4, 100),
        ..StarGazerConfig::default()
    };
    let sim = Simulation::builder(grid)
        .mode(TimeMode::Realtime)
        .start_pose(Pose::new(0.75, 0.75, 0.0))
        .stargazer(sg.clone())
        .start()
        .unwrap();
    let ipc = IpcSettings::isolated("drive");
    let mut c = config(sim.kobuki_path(), sim.stargazer_path(), &state, ipc.clone());
    (
        c.stargazer.angle_sign,
        c.stargazer.mount.x,
        c.stargazer.mount.y,
    ) = (-1, 0.0, 0.0);
    c.stargazer.mount.yaw_deg = 0.0;
    c.stargazer.landmarks = sg
        .landmarks
        .iter()
        .map(|l| apprentice::config::LandmarkConfig {
            id: l.id,
            x: l.x,
            y: l.y,
            yaw_deg: l.yaw.to_degrees(),
        })
        .collect();
    let file = dir.join("apprentice.toml");
    std::fs::write(&file, toml::to_string(&c).unwrap()).unwrap();
    /// Removes the domain's node counter once the daemon and the bench's node are gone
    /// (declared before both, so dropped after them).
    struct Leftovers(IpcSettings);
    impl Drop for Leftovers {
        fn drop(&mut self) {
            let _ = self.0.remove_isolated_leftovers();
        }
    }
    let _leftovers = Leftovers(ipc.clone());
    /// Stops the daemon when the bench ends, whatever happens: SIGTERM, as systemd stops it
    /// (it then removes its iceoryx2 services), and SIGKILL if it has not gone in 5 s.
    struct Reap(std::process::Child);
    impl Drop for Reap {
        fn drop(&mut self) {
            // SAFETY: signalling our own child, not yet reaped.
            unsafe { libc::kill(self.0.id() as libc::pid_t, libc::SIGTERM) };
            let t = Instant::now();
            while t.elapsed() < Duration::from_secs(5) {
                if let Ok(Some(_)) = self.0.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let mut child = Reap(
        std::process::Command::new(env!("CARGO_BIN_EXE_apprentice"))
            .args(["run", "--no-realtime", "--config"])
            .arg(&file)
            .env("RUST_LOG", "error")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap(),
    );
    let node = ClientNode::new(&ipc, "apprentice-bench").unwrap();
    let control = node.control(Duration::from_secs(15)).unwrap();
    let mut watch = node.watch(Duration::from_secs(15)).unwrap();
    let wait = |watch: &mut apprentice::diag::Watcher,
                f: &dyn Fn(&apprentice::diag::Status) -> bool| {
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(30) {
            if let Some(s) = watch.latest_status().unwrap()
                && f(&s)
            {
                return true;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        false
    };
    let ready = wait(&mut watch, &|s| {
        s.mode == Mode::Ready && s.pose.quality == apprentice::diag::PoseQuality::Fused
    });
    assert!(ready, "the daemon did not become ready");
    let r = control
        .request(&Request::Auto, Duration::from_secs(5))
        .unwrap();
    assert_eq!(r.error, None, "{r:?}");
    let pid = child.0.id();
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    std::thread::sleep(Duration::from_millis(500));
    let (t0, c0) = (Instant::now(), cpu_ticks(pid));
    std::thread::sleep(Duration::from_secs(10));
    let (wall, cpu) = (
        t0.elapsed().as_secs_f64(),
        (cpu_ticks(pid) - c0) as f64 / hz,
    );
    let still_driving = watch.latest_status().unwrap().map(|s| s.mode);
    let (rss, hwm) = (status_kb(pid, "VmRSS:"), status_kb(pid, "VmHWM:"));
    record(format!(
        "driving (apprentice run, real time, hw-mocks devices; mode at the end {still_driving:?}): \
         CPU {:.2} % of one core over {wall:.1} s; resident memory {:.1} MB (peak {:.1} MB)",
        100.0 * cpu / wall,
        rss as f64 / 1024.0,
        hwm as f64 / 1024.0
    ));
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(pid as i32, libc::SIGTERM) };
    let _ = child.0.wait();
    drop(sim);
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(5));
    targets = latency, jitter, driving_cpu_and_memory
}
criterion_main!(benches);
