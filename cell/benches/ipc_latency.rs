//! Round-trip latency between two processes: iceoryx2 `gripper_samples` (busy polling, as while a
//! squeeze streams), the same blocking on the `/ready` event (an idle process waking up), and a
//! Unix-domain-socket baseline (non-blocking, spinning) in the same run. iceoryx2 streaming and
//! the socket alternate in blocks of 1,000 round trips (20 each), so that both meet the same
//! machine; each peer blocks while the other transport runs.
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
/// A polling peer idle this long blocks until the next message.
const IDLE_AFTER: Duration = Duration::from_millis(1);
/// Interleaved comparison: blocks per transport and round trips per block.
const BLOCKS: usize = 20;
const BLOCK_ROUNDS: usize = 1_000;
/// Round trips left out at the start of each block (the peer wakes from its blocking wait).
const BLOCK_WARMUP: usize = 50;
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

/// Runs `warmup + rounds` round trips of `round` and keeps the last `rounds`.
fn record(
    times: &mut Times,
    warmup: usize,
    rounds: usize,
    mut round: impl FnMut(u64) -> Result<(u64, u64)>,
) -> Result<()> {
    for i in 0..(warmup + rounds) as u64 {
        let (rtt_ns, one_way_ns) = round(i)?;
        if i >= warmup as u64 {
            times.rtt_ns.push(rtt_ns);
            times.one_way_ns.push(one_way_ns);
        }
    }
    Ok(())
}

/// The bench's iceoryx2 ports and their echo peer; `poll` selects busy polling, otherwise
/// blocking on the event.
struct IoxPair {
    cfg: IpcConfig,
    poll: bool,
    tx: Sender<GripperSample>,
    rx: Receiver<GripperSample>,
    _node: IpcNode,
    peer: Peer,
}

impl IoxPair {
    fn open(poll: bool) -> Result<Self> {
        let cfg = IpcConfig::unique("bench", "ping")?;
        let (_, pong_cfg) = configs(&cfg.cell)?;
        let node = open_node(&cfg, "bench")?;
        let rx = Receiver::<GripperSample>::open(&node, &pong_cfg)?;
        let tx = Sender::<GripperSample>::open(&node, &cfg)?;
        let peer = Peer::spawn(if poll { "iox-poll" } else { "iox-wait" }, &cfg.cell)?;
        // The peer says hello once its receiver exists.
        let hello_deadline = Instant::now() + Duration::from_secs(30);
        loop {
            match rx.recv_timeout(Duration::from_millis(100))? {
                Some(s) if s.kind() == Some(SampleKind::Begin) => break,
                _ if Instant::now() > hello_deadline => {
                    bail!("the peer did not say hello within 30 s")
                }
                _ => {}
            }
        }
        Ok(IoxPair {
            cfg,
            poll,
            tx,
            rx,
            _node: node,
            peer,
        })
    }

    /// One round trip: (round trip, one way) in nanoseconds.
    fn round(&self, i: u64) -> Result<(u64, u64)> {
        if !self.poll {
            std::thread::sleep(IDLE_GAP);
        }
        let mut ping = sample(i, SampleKind::Sample);
        let start = Instant::now();
        ping.effort = wall_ns() as f64;
        self.tx.send(ping)?;
        let echo = if self.poll {
            self.rx.poll_for(STEP_TIMEOUT)?
        } else {
            self.rx.recv_timeout(STEP_TIMEOUT)?
        };
        let elapsed = start.elapsed();
        match echo {
            Some(s) if s.object_id == i => {
                Ok((elapsed.as_nanos() as u64, s.width_mm.max(0.0) as u64))
            }
            other => bail!("round {i}: unexpected echo {other:?}"),
        }
    }

    fn close(mut self) -> Result<()> {
        self.tx.send(sample(0, SampleKind::Abort))?;
        self.peer.finish();
        let cfg = self.cfg.clone();
        drop(self);
        tidy(&cfg)
    }
}

fn measure_iceoryx2(poll: bool, rounds: usize) -> Result<Times> {
    let pair = IoxPair::open(poll)?;
    let mut times = Times::default();
    record(&mut times, WARMUP, rounds, |i| pair.round(i))?;
    pair.close()?;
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
        // Poll while messages stream, block on the event once idle (as the cell does).
        let got = match poll {
            true => match rx.poll_for(IDLE_AFTER)? {
                Some(s) => Some(s),
                None => rx.recv_timeout(STEP_TIMEOUT)?,
            },
            false => rx.recv_timeout(STEP_TIMEOUT)?,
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

/// Reads one message spinning on the non-blocking socket: `Some(true)` read, `Some(false)` the
/// peer closed, `None` nothing arrived within `idle` (a message once begun is always finished,
/// within `STEP_TIMEOUT`).
fn spin_read(
    stream: &mut UnixStream,
    buf: &mut [u8; MSG_LEN],
    idle: Duration,
) -> Result<Option<bool>> {
    let mut filled = 0;
    let start = Instant::now();
    while filled < MSG_LEN {
        match stream.read(&mut buf[filled..]) {
            Ok(0) => return Ok(Some(false)),
            Ok(n) => filled += n,
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                if filled == 0 && start.elapsed() > idle {
                    return Ok(None);
                }
                if start.elapsed() > STEP_TIMEOUT {
                    bail!("socket read timed out");
                }
                std::hint::spin_loop();
            }
            Err(e) => return Err(e.into()),
        }
    }
    Ok(Some(true))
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

/// The bench's end of a Unix-domain socket and its echo peer.
struct UdsPair {
    path: std::path::PathBuf,
    stream: UnixStream,
    peer: Peer,
}

impl UdsPair {
    fn open() -> Result<Self> {
        let path = std::env::temp_dir().join(format!("sortcell-bench-{}.sock", std::process::id()));
        let _ = std::fs::remove_file(&path);
        let listener = UnixListener::bind(&path)?;
        listener.set_nonblocking(true)?;
        let peer = Peer::spawn("uds", &path.to_string_lossy())?;
        let start = Instant::now();
        let stream = loop {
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
        Ok(UdsPair { path, stream, peer })
    }

    /// One round trip: (round trip, one way) in nanoseconds.
    fn round(&mut self, i: u64) -> Result<(u64, u64)> {
        let mut out = [0u8; MSG_LEN];
        let mut back = [0u8; MSG_LEN];
        out[..8].copy_from_slice(&i.to_le_bytes());
        let start = Instant::now();
        out[8..16].copy_from_slice(&wall_ns().to_le_bytes());
        write_all_spinning(&mut self.stream, &out)?;
        if spin_read(&mut self.stream, &mut back, STEP_TIMEOUT)? != Some(true) {
            bail!("round {i}: the peer closed the socket or did not answer");
        }
        let elapsed = start.elapsed();
        if back[..8] != out[..8] {
            bail!("round {i}: unexpected echo");
        }
        let mut one_way = [0u8; 8];
        one_way.copy_from_slice(&back[16..24]);
        Ok((elapsed.as_nanos() as u64, u64::from_le_bytes(one_way)))
    }

    fn close(mut self) -> Result<()> {
        let _ = self.stream.shutdown(std::net::Shutdown::Both);
        self.peer.finish();
        let _ = std::fs::remove_file(&self.path);
        Ok(())
    }
}

/// iceoryx2 streaming and the socket in alternating blocks of `per_block` round trips, so that
/// both meet the same machine: `blocks` blocks each, the first [`BLOCK_WARMUP`] rounds of each
/// block left out. Each idle peer blocks meanwhile (iceoryx2 on its event, the socket in `read`).
fn measure_interleaved(blocks: usize, per_block: usize) -> Result<(Times, Times)> {
    let iox = IoxPair::open(true)?;
    let mut uds = UdsPair::open()?;
    let (mut iox_times, mut uds_times) = (Times::default(), Times::default());
    for _ in 0..blocks {
        record(&mut iox_times, BLOCK_WARMUP, per_block, |i| iox.round(i))?;
        record(&mut uds_times, BLOCK_WARMUP, per_block, |i| uds.round(i))?;
    }
    iox.close()?;
    uds.close()?;
    Ok((iox_times, uds_times))
}

fn uds_peer(path: &str) -> Result<()> {
    let mut stream = UnixStream::connect(path)?;
    stream.set_nonblocking(true)?;
    let mut buf = [0u8; MSG_LEN];
    let start = Instant::now();
    while start.elapsed() < PEER_LIFETIME {
        // Spin while messages stream, block in `read` once idle.
        let got = match spin_read(&mut stream, &mut buf, IDLE_AFTER)? {
            Some(got) => got,
            None => {
                stream.set_nonblocking(false)?;
                stream.set_read_timeout(Some(STEP_TIMEOUT))?;
                let got = match stream.read_exact(&mut buf) {
                    Ok(()) => true,
                    Err(e) if e.kind() == ErrorKind::UnexpectedEof => false,
                    Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                        stream.set_nonblocking(true)?;
                        continue;
                    }
                    Err(e) => return Err(e.into()),
                };
                stream.set_nonblocking(true)?;
                got
            }
        };
        if !got {
            return Ok(());
        }
        let mut sent = [0u8; 8];
        sent.copy_from_slice(&buf[8..16]);
        let one_way = wall_ns().saturating_sub(u64::from_le_bytes(sent));
        buf[16..24].copy_from_slice(&one_way.to_le_bytes());
        write_all_spinning(&mut stream, &buf)?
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
    let (iox, uds) = measure_interleaved(BLOCKS, BLOCK_ROUNDS)?;
    let rounds = BLOCKS * BLOCK_ROUNDS;
    let (poll, poll_rtt) = report("iceoryx2 busy-poll (streaming)", rounds, iox)?;
    let (uds, uds_rtt) = report("unix socket, non-blocking spin", rounds, uds)?;
    report(
        "raw iceoryx2 busy-poll (no event)",
        POLL_ROUNDS,
        measure_raw(POLL_ROUNDS)?,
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
