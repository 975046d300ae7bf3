//! [`LiveServer`]: the recording's channels, live, over the Foxglove WebSocket protocol.
//!
//! The `foxglove` crate's WebSocket server (its own tokio runtime, started here) on its own
//! context, with one channel per [`Topic`]: the same names, schemas and message bytes as the
//! MCAP file ([`Encoder`]), so a Foxglove layout made on a recording works on the live line.
//! Loopback (`127.0.0.1:8765`, Foxglove's default) unless told otherwise. Messages are sent only
//! to clients subscribed to their channel; with no client connected a record costs its encoding.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use foxglove::{
    Context, PartialMetadata, RawChannel, Schema, WebSocketServer, WebSocketServerHandle,
};

use super::schema::{Encoder, Record, RecordError, Topic};
use super::RecordSink;

/// The live view's default address: loopback, Foxglove's default port.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// How long [`LiveServer::stop`] waits for the server's tasks.
const STOP_TIMEOUT: Duration = Duration::from_secs(2);

/// The live view (see the module doc).
pub struct LiveServer {
    _context: Arc<Context>,
    channels: BTreeMap<Topic, Arc<RawChannel>>,
    encoder: Encoder,
    buf: Vec<u8>,
    handle: Option<WebSocketServerHandle>,
    addr: SocketAddr,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

impl LiveServer {
    /// Starts serving on `addr` (`HOST:PORT`; port 0 picks a free one) with channels
    /// `<topic_prefix>/<topic>`; log times are `origin_unix_s` plus the run's clock.
    pub fn start(addr: &str, topic_prefix: &str, origin_unix_s: f64) -> Result<Self, RecordError> {
        let parsed: SocketAddr = addr.parse().map_err(|e| {
            RecordError::Live(format!(
                "'{addr}' is not HOST:PORT (e.g. {DEFAULT_ADDR}): {e}"
            ))
        })?;
        let context = Context::new();
        let mut channels = BTreeMap::new();
        for topic in Topic::ALL {
            let (encoding, data) = topic.schema();
            let channel = context
                .channel_builder(format!("{topic_prefix}/{}", topic.suffix()))
                .message_encoding(topic.message_encoding())
                .schema(Schema::new(topic.schema_name(), encoding, data))
                .build_raw()
                .map_err(|e| RecordError::Live(e.to_string()))?;
            channels.insert(topic, channel);
        }
        let handle = WebSocketServer::new()
            .name("sortcell")
            .context(&context)
            .bind(parsed.ip().to_string(), parsed.port())
            .start_blocking()
            .map_err(|e| RecordError::Live(format!("cannot serve on {addr}: {e}")))?;
        let addr = SocketAddr::new(parsed.ip(), handle.port());
        Ok(LiveServer {
            _context: context,
            channels,
            encoder: Encoder::new(origin_unix_s),
            buf: Vec::with_capacity(1024),
            handle: Some(handle),
            addr,
        })
    }

    /// Where it listens (the real port when started on port 0).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Stops the server, waiting at most two seconds for its connections to close.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        let Some(handle) = self.handle.take() else {
            return;
        };
        let shutdown = handle.stop();
        let (done, wait) = std::sync::mpsc::channel();
        // The crate's wait has no timeout: wait on a thread and give up after STOP_TIMEOUT.
        std::thread::spawn(move || {
            shutdown.wait_blocking();
            let _ = done.send(());
        });
        let _ = wait.recv_timeout(STOP_TIMEOUT);
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shutdown();
    }
}

impl RecordSink for LiveServer {
    fn record(&mut self, record: Record<'_>) -> Result<(), RecordError> {
        let Some(channel) = self.channels.get(&record.topic()) else {
            return Ok(());
        };
        self.buf.clear();
        let log_time = self.encoder.encode(record, &mut self.buf)?;
        channel.log_with_meta(
            &self.buf,
            PartialMetadata {
                log_time: Some(log_time),
            },
        );
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use std::time::Instant;

    use robots::device::{Device, RawSample};
    use serde_json::Value;
    use tungstenite::client::IntoClientRequest;
    use tungstenite::stream::MaybeTlsStream;
    use tungstenite::Message;

    use super::*;
    use crate::record::{Decision, RecordedSample};

    type Socket = tungstenite::WebSocket<MaybeTlsStream<std::net::TcpStream>>;

    /// The next message within `until`, or `None` at the deadline.
    fn next(socket: &mut Socket, until: Instant) -> Option<Message> {
        while Instant::now() < until {
            match socket.read() {
                Ok(m) => return Some(m),
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) => {}
                Err(e) => panic!("websocket: {e}"),
            }
        }
        None
    }

    /// An independent client (tungstenite, the Foxglove WebSocket protocol by hand) sees every
    /// channel advertised with its schema, subscribes, and receives the messages the recording
    /// would hold, stamped with the same log time.
    #[test]
    fn a_websocket_client_receives_the_recording_channels() {
        let mut server = LiveServer::start("127.0.0.1:0", "/sortcell/t/gen3", 0.0).unwrap();
        assert!(server.addr().ip().is_loopback());
        let mut request = format!("ws://{}", server.addr())
            .into_client_request()
            .unwrap();
        request
            .headers_mut()
            .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
        let stream =
            std::net::TcpStream::connect_timeout(&server.addr(), Duration::from_secs(5)).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_millis(50)))
            .unwrap();
        let (mut socket, _) = tungstenite::client(request, MaybeTlsStream::Plain(stream)).unwrap();
        let deadline = Instant::now() + Duration::from_secs(20);

        // serverInfo, then the advertisements of every channel.
        let mut channels: BTreeMap<String, (u64, String, String)> = BTreeMap::new();
        while channels.len() < Topic::ALL.len() {
            let Some(Message::Text(text)) = next(&mut socket, deadline) else {
                continue;
            };
            let v: Value = serde_json::from_str(&text).unwrap();
            if v["op"] == "advertise" {
                for c in v["channels"].as_array().unwrap() {
                    channels.insert(
                        c["topic"].as_str().unwrap().to_string(),
                        (
                            c["id"].as_u64().unwrap(),
                            c["schemaName"].as_str().unwrap().to_string(),
                            c["schemaEncoding"].as_str().unwrap_or("").to_string(),
                        ),
                    );
                }
            }
            assert!(Instant::now() < deadline, "no advertisement: {channels:?}");
        }
        let samples = &channels["/sortcell/t/gen3/gripper_samples"];
        assert_eq!(
            (samples.1.as_str(), samples.2.as_str()),
            ("sortcell.GripperSample", "jsonschema")
        );
        assert_eq!(channels["/sortcell/t/gen3/log"].1, "foxglove.Log");
        let decisions = channels["/sortcell/t/gen3/decisions"].0;
        let subscribe = serde_json::json!({"op": "subscribe", "subscriptions": [
            {"id": 1, "channelId": samples.0}, {"id": 2, "channelId": decisions}]});
        socket
            .send(Message::Text(subscribe.to_string().into()))
            .unwrap();

        let sample = RecordedSample::from_raw(
            7,
            0,
            Device::Force,
            RawSample {
                time_s: 1.25,
                width_mm: 70.5,
                effort: 12.0,
            },
        );
        let decision = Decision {
            object_id: 7,
            time_s: 3.0,
            material: "steel_can".into(),
            expected: Some("metal".into()),
            class: Some("metal".into()),
            bin: Some("metal".into()),
            reason: None,
            attempt: Some(0),
            policy_file: "p.yaml".into(),
            policy_sha256: "00".into(),
            squeeze_attempts: 1,
            place_attempts: 1,
            early: None,
            timings: Default::default(),
            arrived_sim_s: 0.0,
        };
        // The subscription takes effect asynchronously: publish until both arrive.
        let mut got: BTreeMap<u32, (u64, Value)> = BTreeMap::new();
        while got.len() < 2 {
            assert!(Instant::now() < deadline, "nothing received: {got:?}");
            server.record(Record::Sample(&sample)).unwrap();
            server.record(Record::Decision(&decision)).unwrap();
            while let Some(m) = next(&mut socket, Instant::now() + Duration::from_millis(100)) {
                if let Message::Binary(b) = m {
                    assert_eq!(b[0], 0x01, "message data opcode");
                    let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                    let log_time = u64::from_le_bytes(b[5..13].try_into().unwrap());
                    got.insert(sub, (log_time, serde_json::from_slice(&b[13..]).unwrap()));
                }
            }
        }
        assert_eq!(got[&1].0, 1_250_000_000);
        assert_eq!(got[&1].1["width_mm"], 70.5);
        assert_eq!(got[&1].1["force_n"], 12.0);
        assert_eq!(got[&2].0, 3_000_000_000);
        assert_eq!(got[&2].1["class"], "metal");
        let _ = socket.close(None);
        server.stop();
    }

    #[test]
    fn a_bad_address_is_refused_with_the_expected_form() {
        let e = LiveServer::start("localhost", "/p", 0.0).unwrap_err();
        assert!(e.to_string().contains("HOST:PORT"), "{e}");
    }
}
