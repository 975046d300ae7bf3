//! Round-trip latency between two processes: iceoryx2 `gripper_samples` (busy polling, as while a
//! squeeze streams), the same blocking on the `/ready` event (an idle process waking up), and a
//! Unix-domain-socket baseline (non-blocking, spinning) in the same run.
//!
//! The bench re-executes itself as the echo peer (selected by the `SORTCELL_BENCH_PEER`
//! environment variable), sends a 64-byte message (a `GripperSample`), waits for the echo, and
//! prints p50/p99/p99.9/max of the round trip and of the one-way delivery time. One-way: the
//! message carries its send time (wall clock, the same clock in both processes) and the peer
//! returns how long it took to arrive. In the event mode the sender pauses 1 ms before each
//! message, so the peer is really idle (blocked) when it arrives. Bounded iterations; the peer is
//! told to stop and killed at the end in any case.
//!
//! `cargo bench -p sortcell --bench ipc_latency`

use std::io::{ErrorKind, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{bail, Context, Result};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{ipc, ServiceName};
use robots::device::{Device, RawSample};
use sortcell::ipc::{
    cleanup_stale, open_node, remove_cell_files, GripperSample, IpcConfig, IpcNode, Receiver,
    SampleKind, Sender,
};

const PEER_ENV: &str = "SORTCELL_BENCH_PEER";
const ARG_ENV: &str = "SORTCELL_BENCH_PEER_ARG";
const WARMUP: usize = 1_000;
const POLL_ROUNDS: usize = 20_000;
const WAIT_ROUNDS: usize = 5_000;
const STEP_TIMEOUT: Duration = Duration::from_secs(2);
const PEER_LIFETIME: Duration = Duration::from_secs(120);
const MSG_LEN: usize = 64;
/// Pause before each message in the event mode (the peer idles meanwhile).
const IDLE_GAP: Duration = Duration::from_millis(1);

/// Wall-clock nanoseconds modulo 10^15 (exact in an f64; wraps every 11.6 days).
fn wall_ns() -> u64 {
    let ns = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    (ns % 1_000_000_000_000_000) as u64
}

/// Round-trip and one-way times of a run, in nanoseconds.
#[derive(Default)]
struct Times {
    rtt_ns: Vec<u64>,
    one_way_ns: Vec<u64>,
}

/// Kills the peer when the measurement ends, however it ends.
struct Peer(Child);

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Peer {
    fn spawn(mode: &str, arg: &str) -> Result<Peer> {
        let child = Command::new(std::env::current_exe()?)
            .env(PEER_ENV, mode)
            .env(ARG_ENV, arg)
            .stdin(Stdio::null())
            .spawn()
            .context("spawning the peer")?;
        Ok(Peer(child))
    }

    /// Waits up to 5 s for a clean exit (the drop kills it otherwise).
    fn finish(&mut self) {
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(5) {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

/// Removes the bench cell's files (after cleaning a peer that had to be killed).
fn tidy(cfg: &IpcConfig) -> Result<()> {
    cleanup_stale(cfg)?;
    remove_cell_files(cfg)?;
    Ok(())
}

fn sample(i: u64, kind: SampleKind) -> GripperSample {
    let raw = RawSample {
        time_s: i as f64,
        width_mm: 40.0,
        effort: 0.5,
    };
    let mut s = GripperSample::sample(i, 0, Device::Robotiq2F85, raw);
    s.kind = kind.code();
    s
}

fn configs(cell: &str) -> Result<(IpcConfig, IpcConfig)> {
    Ok((IpcConfig::new(cell, "ping")?, IpcConfig::new(cell, "pong")?))
}

/// iceoryx2 round trips; `poll` selects busy polling, otherwise blocking on the event.
fn measure_iceoryx2(poll: bool, rounds: usize) -> Result<Times> {
    let ping_cfg = IpcConfig::unique("bench", "ping")?;
    let (_, pong_cfg) = configs(&ping_cfg.cell)?;
    let node = open_node(&ping_cfg, "bench")?;
    let rx = Receiver::<GripperSample>::open(&node, &pong_cfg)?;
    let tx = Sender::<GripperSample>::open(&node, &ping_cfg)?;
    let mut peer = Peer::spawn(if poll { "iox-poll" } else { "iox-wait" }, &ping_cfg.cell)?;
    // The peer says hello once its receiver exists.
    let hello_deadline = Instant::now() + Duration::from_secs(30);
    loop {
        match rx.recv_timeout(Duration::from_millis(100))? {
            Some(s) if s.kind() == Some(SampleKind::Begin) => break,
            _ if Instant::now() > hello_deadline => bail!("the peer did not say hello within 30 s"),
            _ => {}
        }
    }
    let mut times = Times::default();
    for i in 0..(WARMUP + rounds) as u64 {
        if !poll {
            std::thread::sleep(IDLE_GAP);
        }
        let mut ping = sample(i, SampleKind::Sample);
        let start = Instant::now();
        ping.effort = wall_ns() as f64;
        tx.send(ping)?;
        let echo = if poll {
            rx.poll_for(STEP_TIMEOUT)?
        } else {
            rx.recv_timeout(STEP_TIMEOUT)?
        };
        let elapsed = start.elapsed();
        let echo = match echo {
            Some(s) if s.object_id == i => s,
            other => bail!("round {i}: unexpected echo {other:?}"),
        };
        if i >= WARMUP as u64 {
            times.rtt_ns.push(elapsed.as_nanos() as u64);
            times.one_way_ns.push(echo.width_mm.max(0.0) as u64);
        }
    }
    tx.send(sample(0, SampleKind::Abort))?;
    peer.finish();
    drop(peer);
    drop((tx, rx, node));
    tidy(&ping_cfg)?;
    Ok(times)
}

fn iceoryx2_peer(poll: bool, cell: &str) -> Result<()> {
    let (ping_cfg, pong_cfg) = configs(cell)?;
    let node = open_node(&ping_cfg, "bench-peer")?;
    let rx = Receiver::<GripperSample>::open(&node, &ping_cfg)?;
    let tx = Sender::<GripperSample>::open(&node, &pong_cfg)?;
    tx.send(sample(u64::MAX, SampleKind::Begin))?;
    let start = Instant::now();
    while start.elapsed() < PEER_LIFETIME {
        let got = if poll {
            rx.poll_for(STEP_TIMEOUT)?
        } else {
            rx.recv_timeout(STEP_TIMEOUT)?
        };
        match got {
            Some(s) if s.kind() == Some(SampleKind::Abort) => return Ok(()),
            Some(mut s) => {
                s.width_mm = wall_ns() as f64 - s.effort;
                tx.send(s)?;
            }
            None => {}
        }
    }
    Ok(())
}

type RawPub = Publisher<ipc::Service, GripperSample, ()>;
type RawSub = Subscriber<ipc::Service, GripperSample, ()>;

/// Plain iceoryx2 ports (default QoS, no event) on `sortcell/<cell>/raw/<name>`: the floor
/// that `Sender`/`Receiver` add their notify and bookkeeping to.
fn raw_ports(node: &IpcNode, cell: &str, send: &str, recv: &str) -> Result<(RawPub, RawSub)> {
    let service = |name: &str| -> Result<_> {
        let name = ServiceName::new(&format!("sortcell/{cell}/raw/{name}"))?;
        Ok(node
            .service_builder(&name)
            .publish_subscribe::<GripperSample>()
            .open_or_create()?)
    };
    let publisher = service(send)?.publisher_builder().create()?;
    let subscriber = service(recv)?.subscriber_builder().create()?;
    Ok((publisher, subscriber))
}

fn raw_poll(subscriber: &RawSub) -> Result<Option<GripperSample>> {
    let start = Instant::now();
    while start.elapsed() < STEP_TIMEOUT {
        if let Some(sample) = subscriber.receive()? {
            return Ok(Some(*sample));
        }
        std::hint::spin_loop();
    }
    Ok(None)
}

fn measure_raw(rounds: usize) -> Result<Times> {
    let cfg = IpcConfig::unique("bench", "raw")?;
    let node = open_node(&cfg, "bench")?;
    let (publisher, subscriber) = raw_ports(&node, &cfg.cell, "ping", "pong")?;
    let mut peer = Peer::spawn("raw-poll", &cfg.cell)?;
    let hello_deadline = Instant::now() + Duration::from_secs(30);
    while raw_poll(&subscriber)?.is_none() {
        if Instant::now() > hello_deadline {
            bail!("the raw peer did not say hello within 30 s");
        }
    }
    let mut times = Times::default();
    for i in 0..(WARMUP + rounds) as u64 {
        let mut ping = sample(i, SampleKind::Sample);
        let start = Instant::now();
        ping.effort = wall_ns() as f64;
        publisher.send_copy(ping)?;
        let echo = raw_poll(&subscriber)?;
        let elapsed = start.elapsed();
        let echo = match echo {
            Some(s) if s.object_id == i => s,
            other => bail!("round {i}: unexpected raw echo {other:?}"),
        };
        if i >= WARMUP as u64 {
            times.rtt_ns.push(elapsed.as_nanos() as u64);
            times.one_way_ns.push(echo.width_mm.max(0.0) as u64);
        }
    }
    publisher.send_copy(sample(0, SampleKind::Abort))?;
    peer.finish();
    drop(peer);
    drop((publisher, subscriber, node));
    tidy(&cfg)?;
    Ok(times)
}

fn raw_peer(cell: &str) -> Result<()> {
    let cfg = IpcConfig::new(cell, "raw")?;
    let node = open_node(&cfg, "bench-peer")?;
    let (publisher, subscriber) = raw_ports(&node, cell, "pong", "ping")?;
    let start = Instant::now();
    // Say hello until the parent's subscriber has connected and answers with a ping.
    let mut first = None;
    while first.is_none() && start.elapsed() < Duration::from_secs(30) {
        publisher.send_copy(sample(u64::MAX, SampleKind::Begin))?;
        std::thread::sleep(Duration::from_millis(1));
        first = subscriber.receive()?.map(|s| *s);
    }
    let mut next = first;
    while start.elapsed() < PEER_LIFETIME {
        match next {
            Some(s) if s.kind() == Some(SampleKind::Abort) => return Ok(()),
            Some(mut s) => {
                s.width_mm = wall_ns() as f64 - s.effort;
                publisher.send_copy(s)?;
            }
            None => {}
        }
        next = raw_poll(&subscriber)?;
    }
    Ok(())
}

fn spin_read(stream: &mut UnixStream, buf: &mut [u8; MSG_LEN]) -> Result<bool> {
    let mut filled = 0;
    let start = Instant::now();
    while filled < MSG_LEN {
        match stream.read(&mut buf[filled..]) {
            Ok(0) => return Ok(false),
            Ok(n) => filled += n,
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                if start.elapsed() > STEP_TIMEOUT {
                    bail!("socket read timed out");
                }
                std::hint::spin_loop();
            }
            Err(e) => return Err(e.into()),
        }
    }
    Ok(true)
}

fn write_all_spinning(stream: &mut UnixStream, buf: &[u8]) -> Result<()> {
    let mut written = 0;
    while written < buf.len() {
        match stream.write(&buf[written..]) {
            Ok(n) => written += n,
            Err(e) if e.kind() == ErrorKind::WouldBlock => std::hint::spin_loop(),
            Err(e) => return Err(e.into()),
        }
    }
    Ok(())
}

fn measure_uds(rounds: usize) -> Result<Times> {
    let path = std::env::temp_dir().join(format!("sortcell-bench-{}.sock", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let listener = UnixListener::bind(&path)?;
    listener.set_nonblocking(true)?;
    let mut peer = Peer::spawn("uds", &path.to_string_lossy())?;
    let start = Instant::now();
    let mut stream = loop {
        match listener.accept() {
            Ok((stream, _)) => break stream,
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                if start.elapsed() > Duration::from_secs(30) {
                    bail!("the peer did not connect within 30 s");
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            Err(e) => return Err(e.into()),
        }
    };
    stream.set_nonblocking(true)?;
    let mut out = [0u8; MSG_LEN];
    let mut back = [0u8; MSG_LEN];
    let mut times = Times::default();
    for i in 0..(WARMUP + rounds) as u64 {
        out[..8].copy_from_slice(&i.to_le_bytes());
        let start = Instant::now();
        out[8..16].copy_from_slice(&wall_ns().to_le_bytes());
        write_all_spinning(&mut stream, &out)?;
        if !spin_read(&mut stream, &mut back)? {
            bail!("the peer closed the socket");
        }
        let elapsed = start.elapsed();
        if back[..8] != out[..8] {
            bail!("round {i}: unexpected echo");
        }
        if i >= WARMUP as u64 {
            times.rtt_ns.push(elapsed.as_nanos() as u64);
            let mut one_way = [0u8; 8];
            one_way.copy_from_slice(&back[16..24]);
            times.one_way_ns.push(u64::from_le_bytes(one_way));
        }
    }
    drop(stream);
    peer.finish();
    let _ = std::fs::remove_file(&path);
    Ok(times)
}

fn uds_peer(path: &str) -> Result<()> {
    let mut stream = UnixStream::connect(path)?;
    stream.set_nonblocking(true)?;
    let mut buf = [0u8; MSG_LEN];
    let start = Instant::now();
    while start.elapsed() < PEER_LIFETIME {
        match spin_read(&mut stream, &mut buf) {
            Ok(true) => {
                let mut sent = [0u8; 8];
                sent.copy_from_slice(&buf[8..16]);
                let one_way = wall_ns().saturating_sub(u64::from_le_bytes(sent));
                buf[16..24].copy_from_slice(&one_way.to_le_bytes());
                write_all_spinning(&mut stream, &buf)?
            }
            Ok(false) => return Ok(()),
            Err(_) => {} // idle longer than a step; keep waiting until the lifetime ends
        }
    }
    Ok(())
}

struct Stats {
    p50: f64,
    p99: f64,
    p999: f64,
    max: f64,
}

fn stats(mut ns: Vec<u64>) -> Result<Stats> {
    ns.sort_unstable();
    let at = |q: f64| -> Result<f64> {
        let idx = ((ns.len() as f64 - 1.0) * q).round() as usize;
        ns.get(idx).map(|v| *v as f64 / 1e3).context("no samples")
    };
    Ok(Stats {
        p50: at(0.50)?,
        p99: at(0.99)?,
        p999: at(0.999)?,
        max: at(1.0)?,
    })
}

fn report(name: &str, rounds: usize, times: Times) -> Result<(Stats, Stats)> {
    let rtt = stats(times.rtt_ns)?;
    let one_way = stats(times.one_way_ns)?;
    println!(
        "{name:<34} {rounds:>6}  one-way p50 {:>7.2} p99 {:>7.2} p99.9 {:>8.2} max {:>9.2} | rtt p50 {:>7.2} p99 {:>7.2}",
        one_way.p50, one_way.p99, one_way.p999, one_way.max, rtt.p50, rtt.p99
    );
    Ok((one_way, rtt))
}

fn main() -> Result<()> {
    if let Ok(mode) = std::env::var(PEER_ENV) {
        let arg = std::env::var(ARG_ENV).unwrap_or_default();
        return match mode.as_str() {
            "iox-poll" => iceoryx2_peer(true, &arg),
            "iox-wait" => iceoryx2_peer(false, &arg),
            "uds" => uds_peer(&arg),
            "raw-poll" => raw_peer(&arg),
            other => bail!("unknown peer mode {other:?}"),
        };
    }
    println!("ipc_latency: 64-byte message between two processes; microseconds");
    let (poll, poll_rtt) = report(
        "iceoryx2 busy-poll (streaming)",
        POLL_ROUNDS,
        measure_iceoryx2(true, POLL_ROUNDS)?,
    )?;
    report(
        "raw iceoryx2 busy-poll (no event)",
        POLL_ROUNDS,
        measure_raw(POLL_ROUNDS)?,
    )?;
    let (uds, uds_rtt) = report(
        "unix socket, non-blocking spin",
        POLL_ROUNDS,
        measure_uds(POLL_ROUNDS)?,
    )?;
    let (wait, _) = report(
        "iceoryx2 event wake-up (idle peer)",
        WAIT_ROUNDS,
        measure_iceoryx2(false, WAIT_ROUNDS)?,
    )?;
    println!(
        "socket / iceoryx2 busy-poll: one-way p50 {:.1}x p99 {:.1}x, rtt p50 {:.1}x p99 {:.1}x; event wake-up one-way p50 {:.1} us p99 {:.1} us",
        uds.p50 / poll.p50,
        uds.p99 / poll.p99,
        uds_rtt.p50 / poll_rtt.p50,
        uds_rtt.p99 / poll_rtt.p99,
        wait.p50,
        wait.p99
    );
    Ok(())
}
