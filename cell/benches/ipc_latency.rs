//! Round-trip latency between two processes: iceoryx2 `gripper_samples` (busy polling, as while a
//! squeeze streams), the same blocking on the `/ready` event (an idle process waking up), and a
//! Unix-domain-socket baseline (non-blocking, spinning) in the same run.
//!
//! The bench re-executes itself as the echo peer (selected by the `SORTCELL_BENCH_PEER`
//! environment variable), sends a 64-byte `GripperSample`, waits for the echo, and prints
//! p50/p99/p99.9/max of the round trip and the one-way estimate (half of it). Bounded
//! iterations; the peer is told to stop and killed at the end in any case.
//!
//! `cargo bench -p sortcell --bench ipc_latency`

use std::io::{ErrorKind, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use robots::device::{Device, RawSample};
use sortcell::ipc::{open_node, GripperSample, IpcConfig, Receiver, SampleKind, Sender};

const PEER_ENV: &str = "SORTCELL_BENCH_PEER";
const ARG_ENV: &str = "SORTCELL_BENCH_PEER_ARG";
const WARMUP: usize = 1_000;
const POLL_ROUNDS: usize = 20_000;
const WAIT_ROUNDS: usize = 5_000;
const STEP_TIMEOUT: Duration = Duration::from_secs(2);
const PEER_LIFETIME: Duration = Duration::from_secs(120);
const MSG_LEN: usize = 64;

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
fn measure_iceoryx2(poll: bool, rounds: usize) -> Result<Vec<u64>> {
    let ping_cfg = IpcConfig::unique("bench", "ping")?;
    let (_, pong_cfg) = configs(&ping_cfg.cell)?;
    let node = open_node(&ping_cfg, "bench")?;
    let rx = Receiver::<GripperSample>::open(&node, &pong_cfg)?;
    let tx = Sender::<GripperSample>::open(&node, &ping_cfg)?;
    let mut peer = Peer::spawn(if poll { "iox-poll" } else { "iox-wait" }, &ping_cfg.cell)?;
    // The peer says hello once its receiver exists.
    if rx.recv_timeout(Duration::from_secs(30))?.is_none() {
        bail!("the peer did not say hello within 30 s");
    }
    let mut rtt_ns = Vec::with_capacity(rounds);
    for i in 0..(WARMUP + rounds) as u64 {
        let start = Instant::now();
        tx.send(sample(i, SampleKind::Sample))?;
        let echo = if poll {
            rx.poll_for(STEP_TIMEOUT)?
        } else {
            rx.recv_timeout(STEP_TIMEOUT)?
        };
        let elapsed = start.elapsed();
        match echo {
            Some(s) if s.object_id == i => {}
            other => bail!("round {i}: unexpected echo {other:?}"),
        }
        if i >= WARMUP as u64 {
            rtt_ns.push(elapsed.as_nanos() as u64);
        }
    }
    tx.send(sample(0, SampleKind::Abort))?;
    peer.finish();
    Ok(rtt_ns)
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
            Some(s) => {
                tx.send(s)?;
            }
            None => {}
        }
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

fn measure_uds(rounds: usize) -> Result<Vec<u64>> {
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
    let mut rtt_ns = Vec::with_capacity(rounds);
    for i in 0..(WARMUP + rounds) as u64 {
        out[..8].copy_from_slice(&i.to_le_bytes());
        let start = Instant::now();
        write_all_spinning(&mut stream, &out)?;
        if !spin_read(&mut stream, &mut back)? {
            bail!("the peer closed the socket");
        }
        let elapsed = start.elapsed();
        if back[..8] != out[..8] {
            bail!("round {i}: unexpected echo");
        }
        if i >= WARMUP as u64 {
            rtt_ns.push(elapsed.as_nanos() as u64);
        }
    }
    drop(stream);
    peer.finish();
    let _ = std::fs::remove_file(&path);
    Ok(rtt_ns)
}

fn uds_peer(path: &str) -> Result<()> {
    let mut stream = UnixStream::connect(path)?;
    stream.set_nonblocking(true)?;
    let mut buf = [0u8; MSG_LEN];
    let start = Instant::now();
    while start.elapsed() < PEER_LIFETIME {
        match spin_read(&mut stream, &mut buf) {
            Ok(true) => write_all_spinning(&mut stream, &buf)?,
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

fn report(name: &str, rounds: usize, s: &Stats) {
    println!(
        "{name:<34} {rounds:>6}  rtt p50 {:>8.2}  p99 {:>8.2}  p99.9 {:>8.2}  max {:>9.2}  | one-way p50 {:>7.2}  p99 {:>7.2}",
        s.p50,
        s.p99,
        s.p999,
        s.max,
        s.p50 / 2.0,
        s.p99 / 2.0
    );
}

fn main() -> Result<()> {
    if let Ok(mode) = std::env::var(PEER_ENV) {
        let arg = std::env::var(ARG_ENV).unwrap_or_default();
        return match mode.as_str() {
            "iox-poll" => iceoryx2_peer(true, &arg),
            "iox-wait" => iceoryx2_peer(false, &arg),
            "uds" => uds_peer(&arg),
            other => bail!("unknown peer mode {other:?}"),
        };
    }
    println!("ipc_latency: 64-byte message, two processes, times in microseconds");
    let poll = stats(measure_iceoryx2(true, POLL_ROUNDS)?)?;
    report("iceoryx2 busy-poll (streaming)", POLL_ROUNDS, &poll);
    let uds = stats(measure_uds(POLL_ROUNDS)?)?;
    report("unix socket, non-blocking spin", POLL_ROUNDS, &uds);
    let wait = stats(measure_iceoryx2(false, WAIT_ROUNDS)?)?;
    report("iceoryx2 blocking on event (idle)", WAIT_ROUNDS, &wait);
    println!(
        "iceoryx2 busy-poll vs socket: p50 {:.1}x, p99 {:.1}x lower; event wake-up (one-way) p50 {:.1} us, p99 {:.1} us",
        uds.p50 / poll.p50,
        uds.p99 / poll.p99,
        wait.p50 / 2.0,
        wait.p99 / 2.0
    );
    Ok(())
}
