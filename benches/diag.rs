//! Cost of the diagnostics layer over real iceoryx2 shared memory: publishing a status
//! snapshot (the daemon's IPC thread does it at ≥ 10 Hz), publishing a full 100×100 plan, and
//! a control request's round trip (client → daemon IPC thread → client).

use apprentice::diag::{
    Cell, ClientNode, DaemonEndpoint, EndpointSettings, GridSize, IpcSettings, Plan, Request,
    Response, Status,
};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

const T: Duration = Duration::from_secs(5);

/// A subscriber on another thread that drains everything, as `apprentice diag` would.
fn drainer(settings: IpcSettings, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let node = ClientNode::new(&settings, "bench-drain").unwrap();
        let mut w = node.watch(T).unwrap();
        while !stop.load(Ordering::Relaxed) {
            let _ = w.statuses().unwrap();
            let _ = w.latest_plan().unwrap();
            std::thread::sleep(Duration::from_millis(1));
        }
    })
}

fn publish(c: &mut Criterion) {
    let settings = IpcSettings::isolated("benchpub");
    let mut ep = DaemonEndpoint::create(&EndpointSettings::new(settings.clone())).unwrap();
    let mut status = Status::default();

    c.bench_function("status publish, no subscriber", |b| {
        b.iter(|| {
            status.seq += 1;
            ep.publish_status(black_box(&status)).unwrap();
        })
    });

    let stop = Arc::new(AtomicBool::new(false));
    let drain = drainer(settings.clone(), stop.clone());
    // Let the subscriber connect.
    for _ in 0..50 {
        ep.wait(Duration::from_millis(2)).unwrap();
    }
    c.bench_function("status publish, one subscriber", |b| {
        b.iter(|| {
            status.seq += 1;
            ep.publish_status(black_box(&status)).unwrap();
        })
    });

    let all: Vec<Cell> = (0..100u16)
        .flat_map(|r| (0..100u16).map(move |c| Cell::new(c, r)))
        .collect();
    let plan = Plan {
        grid: Some(GridSize::new(100, 100)),
        revision: 1,
        path: all.clone(),
        blocked: vec![Cell::new(3, 3); 50],
        destination: Some(Cell::new(99, 99)),
        taught: all,
    };
    c.bench_function(
        "plan publish, 100x100 path and route, one subscriber",
        |b| b.iter(|| ep.publish_plan(black_box(&plan)).unwrap()),
    );
    stop.store(true, Ordering::Relaxed);
    drain.join().unwrap();
    drop(ep);
    remove_domain_leftovers(&settings);
}

fn round_trip(c: &mut Criterion) {
    let settings = IpcSettings::isolated("benchrt");
    let stop = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let daemon = {
        let (settings, stop) = (settings.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut s = EndpointSettings::new(settings);
            s.grid = Some(GridSize::new(10, 10));
            let mut ep = DaemonEndpoint::create(&s).unwrap();
            ready_tx.send(()).unwrap();
            // The daemon's IPC loop: sleeps on the wake event, answers at once.
            while !stop.load(Ordering::Relaxed) {
                ep.wait(Duration::from_millis(20)).unwrap();
                while let Some(r) = ep.take_request().unwrap() {
                    r.respond(&Response::accepted("ok")).unwrap();
                }
            }
        })
    };
    ready_rx.recv().unwrap();
    let node = ClientNode::new(&settings, "bench-ctl").unwrap();
    let ctl = node.control(T).unwrap();
    c.bench_function("control request round trip (status)", |b| {
        b.iter(|| ctl.request(black_box(&Request::Status), T).unwrap())
    });
    c.bench_function("control request round trip (block C,R, validated)", |b| {
        b.iter(|| {
            ctl.request(black_box(&Request::Block(Cell::new(4, 5))), T)
                .unwrap()
        })
    });
    stop.store(true, Ordering::Relaxed);
    daemon.join().unwrap();
    drop((ctl, node));
    remove_domain_leftovers(&settings);
}

/// iceoryx2 keeps a small global segment per domain in /dev/shm; these domains are one-off.
fn remove_domain_leftovers(settings: &IpcSettings) {
    let Some(prefix) = settings.prefix.as_deref() else {
        return;
    };
    for e in std::fs::read_dir("/dev/shm")
        .into_iter()
        .flatten()
        .flatten()
    {
        if e.file_name().to_string_lossy().starts_with(prefix) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

criterion_group!(benches, publish, round_trip);
criterion_main!(benches);
