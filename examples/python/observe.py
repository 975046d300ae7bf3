#!/usr/bin/env python3
"""Watch a running sortcell cell from Python: list its iceoryx2 services, print its estimates live.

    python3 -m venv .venv && .venv/bin/pip install 'iceoryx2==0.10.*'
    .venv/bin/python examples/python/observe.py --cell line1            # while `sortcell run` runs
    .venv/bin/python examples/python/observe.py --cell line1 --list     # the services, then exit
    .venv/bin/python examples/python/observe.py --cell line1 --json --count 10

The observer is a read-only subscriber of the `estimates` topic: it creates no service, publishes
nothing, and must never slow the cell. That topic is lossless (a subscriber whose buffer is full
makes the estimator wait, for at most 2 s), so one thread does nothing but drain the subscriber
into a bounded queue (dropping, and counting, what the printer cannot keep up with), and the main
thread prints.

How it finds the cell (the same iceoryx2 config the cell builds in cell/src/ipc/node.rs):
  - prefix of every iceoryx2 file:  sc_<cell>_
  - root directory:                 <iceoryx2 root, /tmp/iceoryx2/ on Linux>sortcell/<cell>/
  - service names:                  <prefix>/<cell>/<arm>/<topic>, prefix `sortcell` unless the
                                    cell config's `service_prefix` says otherwise, arm `gen3` or
                                    `ur10`, topic gripper_samples | estimates | commands | results
                                    | heartbeat (each with an event service <topic>/ready)

Exit codes: 0 done (--count reached, the cell stopped, --timeout, Ctrl-C), 1 no such cell within
--wait, 2 the cell's estimates service has another layout than the one below (update it).
"""

import argparse
import collections
import ctypes
import json
import math
import os
import sys
import threading
import time

import iceoryx2 as iox2

# --- Wire layouts: mirror cell/src/ipc/payload.rs (type name, fields in order, size). ---------
# When the cell bumps a type name (`sortcell::v3::...`) or adds a field,
# change it here; the size check below and the service's own type check catch a mismatch.


def static_string(capacity):
    """iceoryx2 StaticString<N>: N data bytes + a NUL byte, then `len: u64` (8-aligned)."""
    return type(
        f"StaticString{capacity}",
        (ctypes.Structure,),
        {"_fields_": [("data", ctypes.c_uint8 * (capacity + 1)), ("len", ctypes.c_uint64)]},
    )


class EstimateMsg(ctypes.Structure):
    """`sortcell::v3::EstimateMsg` on `<prefix>/<cell>/<arm>/estimates`. NaN = absent."""

    TYPE_NAME = "sortcell::v3::EstimateMsg"
    SIZE = 352
    _fields_ = [
        ("object_id", ctypes.c_uint64),
        ("attempt", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),  # 0 running, 1 final, 2 provisional
        ("status", ctypes.c_uint32),  # 0 ok, 1 rejected
        ("samples", ctypes.c_uint32),
        ("run_id", ctypes.c_uint32),  # the run's identity (a new run, a new id)
        ("_pad", ctypes.c_uint32),
        ("contact_width_mm", ctypes.c_double),
        ("l0_mm", ctypes.c_double),
        ("contact_area_mm2", ctypes.c_double),
        ("max_strain", ctypes.c_double),
        ("max_force_n", ctypes.c_double),
        ("linear_modulus_pa", ctypes.c_double),
        ("moduli_pa", ctypes.c_double * 4),  # at 0, 5, 40, 70 % strain
        ("kv_k_pa", ctypes.c_double),
        ("kv_eta_pa_s", ctypes.c_double),
        ("kv_r2", ctypes.c_double),
        ("hc_k_pa", ctypes.c_double),
        ("hc_eta_pa_s", ctypes.c_double),
        ("hc_n", ctypes.c_double),
        ("hc_r2", ctypes.c_double),
        ("hysteresis_energy_j", ctypes.c_double),
        ("hc_k_se_pa", ctypes.c_double),  # provisional: standard errors of K, eta, n
        ("hc_eta_se_pa_s", ctypes.c_double),
        ("hc_n_se", ctypes.c_double),
        ("time_s", ctypes.c_double),  # provisional: device time of its last sample
        ("reason", static_string(128)),
    ]

    @classmethod
    def type_name(cls):
        """The name iceoryx2 compares with the service's (see iceoryx2.get_type_name)."""
        return cls.TYPE_NAME


STATUS = {0: "ok", 1: "rejected"}
KIND = {0: "running", 1: "final", 2: "provisional"}

if ctypes.sizeof(EstimateMsg) != EstimateMsg.SIZE:
    raise SystemExit(f"EstimateMsg is {ctypes.sizeof(EstimateMsg)} bytes, the cell's {EstimateMsg.SIZE}")

# --- End of the wire layouts. -------------------------------------------------------------------

TOPICS = ("gripper_samples", "estimates", "commands", "results", "heartbeat", "verdicts")


def cell_config(cell, root=None):
    """The iceoryx2 config of `cell`: prefix sc_<cell>_, root <iceoryx2 root>/sortcell/<cell>/."""
    config = iox2.config.default()
    base = root or config.global_cfg.root_path.to_string()
    config.global_cfg.prefix = iox2.FileName.new(f"sc_{cell}_")
    config.global_cfg.root_path = iox2.Path.new(f"{base.rstrip('/')}/sortcell/{cell}/")
    return config


def list_services(config):
    """(name, pattern) of every service of the cell, sorted by name."""
    services = iox2.Service.list(config, iox2.ServiceType.Ipc)
    return sorted((s.name().to_string(), str(s.messaging_pattern())) for s in services)


def find_estimates(services, prefix, cell, arm):
    """The estimates service's name (the arm found from the names when not given)."""
    for name, pattern in services:
        parts = name.split("/")
        if (
            pattern.endswith("PublishSubscribe")
            and len(parts) == 4
            and parts[0] == prefix
            and parts[1] == cell
            and parts[3] == "estimates"
            and arm in (None, parts[2])
        ):
            return name
    return None


def absent(value):
    return value is None or (isinstance(value, float) and math.isnan(value))


def as_dict(msg):
    """An estimate as JSON-ready values (NaN becomes None)."""
    out = {}
    for name, _ in EstimateMsg._fields_:
        if name.startswith("_"):
            continue  # padding
        value = getattr(msg, name)
        if name == "reason":
            value = bytes(value.data[: min(value.len, 128)]).decode("ascii", "replace")
        elif name == "moduli_pa":
            value = [None if math.isnan(v) else v for v in value]
        elif name == "status":
            value = STATUS.get(value, f"unknown code {value}")
        elif name == "kind":
            out["is_final"] = value == 1
            value = KIND.get(value, f"unknown code {value}")
        elif isinstance(value, float) and math.isnan(value):
            value = None
        out[name] = value
    return out


def fmt(value, scale=1.0, digits=1):
    return "-" if absent(value) else f"{value / scale:.{digits}f}"


def human(e):
    """One line per estimate, the policy's features first."""
    line = (
        f"object {e['object_id']:>5} attempt {e['attempt']} {e['kind']:<11} "
        f"{e['status']:<8} samples {e['samples']:>5}  "
        f"K {fmt(e['hc_k_pa'], 1e3)} kPa  eta {fmt(e['hc_eta_pa_s'], 1e3)} kPa s  "
        f"n {fmt(e['hc_n'], digits=2)}  R2 {fmt(e['hc_r2'], digits=3)}  "
        f"E_lin {fmt(e['linear_modulus_pa'], 1e3)} kPa  max strain {fmt(e['max_strain'], digits=3)}"
    )
    return line + (f"  ({e['reason']})" if e["reason"] else "")


class Drain(threading.Thread):
    """Owns the node and the subscriber; moves every estimate into a bounded queue at once."""

    def __init__(self, config, service, queue_len):
        super().__init__(daemon=True)
        self.config, self.service = config, service
        self.queue = collections.deque()
        self.queue_len = queue_len
        self.dropped = 0
        self.publishers_seen = False
        self.last_publisher = time.monotonic()
        self.error = None
        self.ready = threading.Event()
        self.stop = threading.Event()
        self.lock = threading.Lock()

    def run(self):
        try:
            node = (
                iox2.NodeBuilder.new()
                .name(iox2.NodeName.new("observer"))
                .config(self.config)
                # Ctrl-C is the main thread's: iceoryx2 installs no handler.
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                .create(iox2.ServiceType.Ipc)
            )
            service = (
                node.service_builder(iox2.ServiceName.new(self.service))
                .publish_subscribe(EstimateMsg)
                .open()
            )
            buffer = service.static_config.subscriber_max_buffer_size
            subscriber = service.subscriber_builder().buffer_size(buffer).create()
        except Exception as error:  # noqa: BLE001 - reported by the main thread
            self.error = error
            self.ready.set()
            return
        self.ready.set()
        try:
            self.drain(service, subscriber)
        except Exception as error:  # noqa: BLE001 - reported by the main thread
            self.error = error

    def drain(self, service, subscriber):
        while not self.stop.is_set():
            sample = subscriber.receive()
            if sample is None:
                now = time.monotonic()
                if service.dynamic_config.number_of_publishers > 0:
                    self.publishers_seen, self.last_publisher = True, now
                time.sleep(0.002)
                continue
            msg = EstimateMsg.from_buffer_copy(
                ctypes.string_at(sample.payload(), ctypes.sizeof(EstimateMsg))
            )
            sample.delete()  # hand it back to the estimator at once
            with self.lock:
                if len(self.queue) >= self.queue_len:
                    self.queue.popleft()
                    self.dropped += 1
                self.queue.append(msg)

    def cell_stopped(self, grace_s):
        """True once the estimator's publisher has been gone for `grace_s`."""
        return self.publishers_seen and time.monotonic() - self.last_publisher > grace_s

    def take(self):
        with self.lock:
            items = list(self.queue)
            self.queue.clear()
            return items


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cell", default="line1", help="the cell name (`sortcell run --cell`, or the config's `cell:`)")
    parser.add_argument("--arm", choices=("gen3", "ur10"), help="the arm's service name (default: found from the services)")
    parser.add_argument("--prefix", default="sortcell", help="first segment of the service names (the config's service_prefix)")
    parser.add_argument("--root", help="iceoryx2 root directory (default: iceoryx2's, /tmp/iceoryx2/ on Linux)")
    parser.add_argument("--list", action="store_true", help="list the cell's services and exit")
    parser.add_argument("--running", action="store_true", help="also print the running and provisional estimates during each squeeze")
    parser.add_argument("--json", action="store_true", help="one JSON object per estimate")
    parser.add_argument("--count", type=int, help="exit after this many final estimates")
    parser.add_argument("--wait", type=float, default=30.0, help="seconds to wait for the cell to appear (default 30)")
    parser.add_argument("--timeout", type=float, help="exit after this many seconds")
    parser.add_argument("--queue", type=int, default=10000, help="estimates held for printing before the oldest are dropped")
    args = parser.parse_args()

    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    config = cell_config(args.cell, args.root)
    started = time.monotonic()
    say = lambda text: print(text, file=sys.stderr, flush=True)  # noqa: E731
    say(f"waiting for cell {args.cell} (iceoryx2 prefix sc_{args.cell}_, root {config.global_cfg.root_path.to_string()})")
    service = None
    while service is None:
        services = list_services(config)
        service = find_estimates(services, args.prefix, args.cell, args.arm)
        if service is None:
            if time.monotonic() - started > args.wait:
                say(f"no service {args.prefix}/{args.cell}/{args.arm or '<arm>'}/estimates after {args.wait:.0f} s: is the cell running?")
                return 1
            time.sleep(0.01)
    if not args.list:
        # Subscribe first: the topic keeps no history, so what is sent before is not seen.
        drain = Drain(config, service, args.queue)
        drain.start()
        drain.ready.wait()
        if drain.error is not None:
            say(f"cannot subscribe to {service}: {drain.error} (does {EstimateMsg.TYPE_NAME}, {EstimateMsg.SIZE} bytes, match the cell's payload.rs?)")
            return 2
    # The cell opens its services one after the other: give it a moment to open all five.
    expected = {f"{service.rsplit('/', 1)[0]}/{topic}" for topic in TOPICS}
    deadline = time.monotonic() + 1.0
    while not expected <= {name for name, _ in services} and time.monotonic() < deadline:
        time.sleep(0.01)
        services = list_services(config)
    for name, pattern in services:
        say(f"service {name:<48} {pattern.split('.')[-1]}")
    if args.list:
        return 0
    say(f"subscribed to {service} ({EstimateMsg.TYPE_NAME})")

    finals = 0
    try:
        while True:
            for msg in drain.take():
                estimate = as_dict(msg)
                finals += estimate["is_final"]
                if estimate["is_final"] or args.running:
                    print(json.dumps(estimate) if args.json else human(estimate), flush=True)
                if args.count is not None and finals >= args.count:
                    return 0
            if drain.error is not None:
                say(f"receiving from {service}: {drain.error}")
                return 2
            if drain.cell_stopped(grace_s=1.0):
                say(f"the cell stopped ({finals} final estimates, {drain.dropped} dropped)")
                return 0
            if args.timeout is not None and time.monotonic() - started > args.timeout:
                say(f"--timeout: {finals} final estimates, {drain.dropped} dropped")
                return 0
            time.sleep(0.01)
    except KeyboardInterrupt:
        say(f"{finals} final estimates, {drain.dropped} dropped")
        return 0
    except BrokenPipeError:  # `observe.py | head`: the reader is gone
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - nothing more is written
        return 0
    finally:
        drain.stop.set()
        drain.join(timeout=1.0)


if __name__ == "__main__":
    sys.exit(main())
