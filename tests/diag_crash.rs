//! After `kill -9` of a daemon, a new one takes over the same domain (dead-node cleanup) and
//! clients reach it.
//!
//! The crashing daemon is this test binary re-run as a child, in `crashing_daemon_child`
//! (ignored, so it runs only when the parent asks for it).

use apprentice::diag::{
    ClientNode, DaemonEndpoint, EndpointSettings, IpcSettings, Request, Response,
};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const PREFIX_ENV: &str = "APPRENTICE_TEST_CRASH_PREFIX";
const ROOT_ENV: &str = "APPRENTICE_TEST_CRASH_ROOT";
const T: Duration = Duration::from_secs(5);

#[test]
#[ignore = "helper: run by kill_9_of_the_daemon_leaves_the_domain_usable"]
fn crashing_daemon_child() {
    let (Ok(prefix), Ok(root)) = (std::env::var(PREFIX_ENV), std::env::var(ROOT_ENV)) else {
        panic!("run by kill_9_of_the_daemon_leaves_the_domain_usable only");
    };
    let settings = IpcSettings {
        prefix: Some(prefix),
        root: Some(root.into()),
        ..IpcSettings::default()
    };
    let mut ep = DaemonEndpoint::create(&EndpointSettings::new(settings)).unwrap();
    println!("READY");
    loop {
        ep.wait(Duration::from_millis(10)).unwrap();
        while let Some(r) = ep.take_request().unwrap() {
            r.respond(&Response::accepted("from the doomed daemon"))
                .unwrap();
        }
    }
}

#[test]
fn kill_9_of_the_daemon_leaves_the_domain_usable() {
    let settings = IpcSettings::isolated("crash");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "crashing_daemon_child",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(PREFIX_ENV, settings.prefix.as_deref().unwrap())
        .env(ROOT_ENV, settings.root.as_ref().unwrap())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    let start = Instant::now();
    while !line.contains("READY") {
        line.clear();
        assert!(
            out.read_line(&mut line).unwrap() > 0,
            "the child daemon did not start"
        );
        assert!(start.elapsed() < Duration::from_secs(20));
    }
    let node = ClientNode::new(&settings, "crash-client").unwrap();
    let r = node
        .control(T)
        .unwrap()
        .request(&Request::Status, T)
        .unwrap();
    assert_eq!(r.message, "from the doomed daemon");

    child.kill().unwrap(); // SIGKILL: no destructor runs, the ports stay registered
    child.wait().unwrap();

    // A new daemon in the same domain: its one-publisher/one-server slots are held by the
    // dead node until cleanup frees them.
    let mut ep = DaemonEndpoint::create(&EndpointSettings::new(settings.clone()))
        .expect("a new daemon after kill -9");
    let client_thread = {
        let settings = settings.clone();
        std::thread::spawn(move || {
            let node = ClientNode::new(&settings, "crash-client-2").unwrap();
            node.control(T).unwrap().request(&Request::Teach, T)
        })
    };
    let start = Instant::now();
    let mut answered = false;
    while !answered && start.elapsed() < T {
        ep.wait(Duration::from_millis(10)).unwrap();
        while let Some(r) = ep.take_request().unwrap() {
            assert_eq!(r.request(), &Request::Teach);
            r.respond(&Response::accepted("from the new daemon"))
                .unwrap();
            answered = true;
        }
    }
    let r = client_thread.join().unwrap().unwrap();
    assert_eq!(r.message, "from the new daemon");
    drop((ep, node));
    // As tests/diag_common does: the domain's global segment would stay in /dev/shm.
    if let Ok(dir) = std::fs::read_dir("/dev/shm") {
        for e in dir.flatten() {
            if e.file_name()
                .to_string_lossy()
                .starts_with(settings.prefix.as_deref().unwrap())
            {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}
