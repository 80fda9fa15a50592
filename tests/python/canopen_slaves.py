#!/usr/bin/env python3
"""CiA 402 slaves for vpg's interop test (tests/tests/vcan_canopen_slaves.rs).

Each slave is a python-canopen LocalNode built from a vendor's EDS (cia402_csp_drive.eds):
its SDO server and NMT slave are python-canopen's own. This script adds what a CSP drive
does beyond that, as a drive's firmware would:

- a CiA 402 state machine driven by the controlword (0x6040), reported in the statusword
  (0x6041); 0x6060 written by SDO is mirrored to 0x6061 (the drive runs CSP only, mode 8);
- RPDO1 decoded by the mapping the master wrote into 0x1600 over SDO (so a wrong remap shows
  up as wrong targets), accepted in NMT Operational only, on the COB-ID of 0x1400:01;
- synchronous TPDO1 (0x1800:02 = 1): on each SYNC the slave latches the last target (CSP:
  the position follows the target exactly, one SYNC late) and sends 0x1A00's objects. In a
  stepped run SYNC is the clock, so the slaves answer every SYNC, however fast or slow it
  comes; heartbeats go out on python-canopen's timer (0x1017) and also every 0x1017 SYNC
  periods, so a controller counting cycles sees them at its own rate.

It records, per node, every target it accepted with the SYNC count at reception, and writes
them as JSON when the master stops the nodes (NMT stop) or after --timeout-s.
"""

import argparse
import json
import struct
import sys
import threading
import time

import canopen

SW_MASK = 0x6F
STATES = {
    "switch_on_disabled": 0x40,
    "ready_to_switch_on": 0x21,
    "switched_on": 0x23,
    "operation_enabled": 0x27,
}


class Drive:
    def __init__(self, network, node_id, eds, product=None, device_type=None):
        od = canopen.import_od(eds, node_id)
        if product is not None:
            od[0x1018][2].default = product
        if device_type is not None:
            od[0x1000].default = device_type
        self.node = canopen.LocalNode(node_id, od)
        self.id = node_id
        network.add_node(self.node)
        self.network = network
        self.state = "switch_on_disabled"
        self.last_cw = 0
        self.target = None
        self.position = 0
        self.syncs = 0
        self.received = []  # [sync count at reception, target increments, state]
        self.sdo_writes = []
        self.bad_rpdo = 0
        self.node.add_write_callback(self.on_write)
        self.set(0x6041, 0, STATES[self.state], "<H")

    def set(self, index, sub, value, fmt):
        # The drive's own update of its dictionary (not an SDO write: no callbacks).
        self.node.data_store.setdefault(index, {})[sub] = struct.pack(fmt, value)

    def get_u32(self, index, sub):
        return struct.unpack("<I", self.node.get_data(index, sub))[0]

    def get_u8(self, index, sub):
        return self.node.get_data(index, sub)[0]

    def on_write(self, index, subindex, od, data):
        self.sdo_writes.append([index, subindex, data.hex()])
        if index == 0x6060:
            # A CSP-only drive: the display follows only mode 8.
            mode = struct.unpack("<b", data)[0]
            self.set(0x6061, 0, mode if mode == 8 else 0, "<b")

    def mapping(self, index):
        """(index, sub, bits) of each mapped object of 0x1600 / 0x1A00."""
        out = []
        for k in range(1, self.get_u8(index, 0) + 1):
            e = self.get_u32(index, k)
            out.append((e >> 16, (e >> 8) & 0xFF, e & 0xFF))
        return out

    def apply_controlword(self, cw):
        s = self.state
        rising_reset = cw & 0x80 and not self.last_cw & 0x80
        self.last_cw = cw
        if s == "fault":
            if rising_reset:
                s = "switch_on_disabled"
        elif cw & 0x02 == 0:  # disable voltage
            s = "switch_on_disabled"
        elif cw & 0x04 == 0:  # quick stop
            s = "switch_on_disabled"
        elif cw & 0x8F == 0x06 or (cw & 0x8F == 0x07 and s == "operation_enabled"):
            s = "ready_to_switch_on" if cw & 0x8F == 0x06 else "switched_on"
        elif cw & 0x8F == 0x07 and s in ("ready_to_switch_on", "switched_on"):
            s = "switched_on"
        elif cw & 0x8F == 0x0F and s in ("switched_on", "operation_enabled"):
            s = "operation_enabled"
        if s == "operation_enabled" and self.state != s:
            self.target = None
        self.state = s
        self.set(0x6041, 0, STATES.get(s, 0x08), "<H")

    def on_rpdo(self, can_id, data, timestamp):
        if self.node.nmt.state != "OPERATIONAL":
            return
        fields = {}
        bit = 0
        raw = int.from_bytes(bytes(data), "little")
        for index, sub, bits in self.mapping(0x1600):
            fields[(index, sub)] = (raw >> bit) & ((1 << bits) - 1)
            bit += bits
        if bit > 8 * len(data) or (0x6040, 0) not in fields or (0x607A, 0) not in fields:
            self.bad_rpdo += 1
            return
        cw = fields[(0x6040, 0)]
        target = fields[(0x607A, 0)]
        if target >= 1 << 31:
            target -= 1 << 32
        self.apply_controlword(cw)
        self.set(0x6040, 0, cw, "<H")
        self.set(0x607A, 0, target, "<i")
        if self.state == "operation_enabled" and self.get_u8(0x6061, 0) == 8:
            self.target = target
            self.received.append([self.syncs, target])

    def on_sync(self):
        self.syncs += 1
        if self.node.nmt.state != "OPERATIONAL":
            return
        # CSP: the position reached at this SYNC is the target latched at the last one.
        if self.target is not None:
            self.position = self.target
        self.set(0x6064, 0, self.position, "<i")
        period = struct.unpack("<H", self.node.get_data(0x1017, 0))[0]
        if period and self.syncs % period == 0:
            self.network.send_message(0x700 + self.id, [0x05])
        cob = self.get_u32(0x1800, 1)
        if cob & 0x80000000 or self.get_u8(0x1800, 2) != 1:
            return
        raw = 0
        bit = 0
        for index, sub, bits in self.mapping(0x1A00):
            v = int.from_bytes(self.node.get_data(index, sub), "little")
            raw |= (v & ((1 << bits) - 1)) << bit
            bit += bits
        self.network.send_message(cob & 0x7FF, raw.to_bytes((bit + 7) // 8, "little"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--iface", required=True)
    ap.add_argument("--eds", required=True)
    ap.add_argument("--nodes", required=True, help="node IDs, comma-separated")
    ap.add_argument("--wrong-product", type=int, default=None, help="this node reports another product code")
    ap.add_argument("--wrong-device-type", type=int, default=None, help="this node reports a non-402 device type")
    ap.add_argument("--out", required=True)
    ap.add_argument("--ready", required=True, help="file written once the slaves are up")
    ap.add_argument("--timeout-s", type=float, default=120.0)
    a = ap.parse_args()

    network = canopen.Network()
    network.connect(interface="socketcan", channel=a.iface)
    drives = {}
    for n in [int(x) for x in a.nodes.split(",")]:
        drives[n] = Drive(
            network,
            n,
            a.eds,
            product=0x00004021 if n == a.wrong_product else None,
            device_type=0x00020191 if n == a.wrong_device_type else None,
        )
    lock = threading.Lock()
    stopped = threading.Event()
    nmt_seen = []

    def sync(can_id, data, timestamp):
        with lock:
            for d in drives.values():
                d.on_sync()

    def nmt(can_id, data, timestamp):
        nmt_seen.append(list(data))
        if len(data) == 2 and data[0] == 0x02:
            stopped.set()
        if len(data) == 2 and data[0] in (0x81, 0x82):
            # CiA 301 reset (the master's first word): python-canopen leaves a LocalNode
            # INITIALISING; a node sends its boot-up message and enters pre-operational by
            # itself, and Reset Node also restarts the application (CiA 402 state machine).
            with lock:
                for d in drives.values():
                    if data[1] in (0, d.id):
                        if data[0] == 0x81:
                            d.state = "switch_on_disabled"
                            d.set(0x6041, 0, STATES[d.state], "<H")
                        d.node.nmt.send_command(0)
                        d.node.nmt.send_command(0x80)

    network.subscribe(0x080, sync)
    network.subscribe(0x000, nmt)
    for d in drives.values():
        network.subscribe(d.get_u32(0x1400, 1) & 0x7FF, lambda i, m, t, d=d: d.on_rpdo(i, m, t))
        d.node.nmt.send_command(0)  # boot-up message
        # CiA 301: after boot-up a node enters pre-operational by itself (python-canopen
        # leaves a LocalNode INITIALISING); its heartbeat producer (0x1017) starts here.
        d.node.nmt.send_command(0x80)
    with open(a.ready, "w") as f:
        f.write("ready\n")
    stopped.wait(a.timeout_s)
    time.sleep(0.2)
    out = {
        "stopped_by_nmt": stopped.is_set(),
        "nmt": nmt_seen,
        "nodes": {
            str(n): {
                "state": d.state,
                "nmt_state": d.node.nmt.state,
                "syncs": d.syncs,
                "received": d.received,
                "bad_rpdo": d.bad_rpdo,
                "sdo_writes": d.sdo_writes,
                "rpdo_mapping": d.mapping(0x1600),
                "tpdo_mapping": d.mapping(0x1A00),
                "mode_display": d.get_u8(0x6061, 0),
                "sync_overflow": d.get_u8(0x1019, 0),
                "heartbeat_ms": struct.unpack("<H", d.node.get_data(0x1017, 0))[0],
                "sw_limits": list(struct.unpack("<ii", d.node.get_data(0x607D, 1) + d.node.get_data(0x607D, 2))),
                "following_error_window": d.get_u32(0x6065, 0),
                "rpdo_cob": d.get_u32(0x1400, 1),
                "tpdo_cob": d.get_u32(0x1800, 1),
                "tpdo_type": d.get_u8(0x1800, 2),
            }
            for n, d in drives.items()
        },
    }
    with open(a.out, "w") as f:
        json.dump(out, f)
    network.disconnect()
    return 0


if __name__ == "__main__":
    sys.exit(main())
