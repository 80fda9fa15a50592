#!/usr/bin/env python3
"""python-canopen as the CANopen master of one `vpg rig actuators` drive.

Run by tests/tests/vcan_canopen_master.rs on a real (v)CAN interface. Everything here is
done with python-canopen's own SDO client, EDS reader, PDO codec and CiA 402 state machine
(BaseNode402); the script only measures and prints one JSON object on stdout, the Rust test
asserts the numbers.

Steps (the drive starts in pre-operational):
 1. SDO reads of 0x1000, 0x1018, 0x6041, 0x1008 (36 bytes: segmented upload).
 2. Every readable object of the EDS uploaded and compared with the EDS (python-canopen's
    parse of our EDS); process values (PDO-mappable, read-only) are compared by size only.
    The (index, sub-index) of every upload is reported, so the test can check that each
    readable entry of the EDS file was read.
 3. Error cases: the abort codes the drive answers.
 4. A segmented download (0x2100 actuator name) read back.
 5. The PDO configuration read back (tpdo.read(), rpdo.read()).
 6. The CiA 402 walk by SDO with BaseNode402 to OPERATION ENABLED, CSP mode set.
 7. NMT start, then a 1 kHz CSP stream in stepped mode: per cycle one RPDO (encoded by
    python-canopen from the drive's own mapping; E2E CRC-8/SAE-J1850 and alive counter
    computed here when the mapping has them), one SYNC with counter, and the TPDO answer
    awaited; setpoints and feedback positions are returned.
 8. NMT stop: heartbeats with state Stopped, no TPDO on SYNC, no SDO answer; NMT start: the
    CSP stream resumes, every SYNC answered. Then NMT stop (the process goes on serving;
    the test ends it with SIGTERM).
"""

import argparse
import json
import math
import sys
import threading
import time

import canopen
from canopen.profiles.p402 import BaseNode402
from canopen.sdo.exceptions import SdoAbortedError


def crc8_sae_j1850(data):
    """CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, xorout 0xFF), bit by bit (no table)."""
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def abort_code(fn):
    try:
        fn()
    except SdoAbortedError as e:
        return e.code
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--iface", required=True)
    ap.add_argument("--eds", required=True)
    ap.add_argument("--node", type=int, default=1)
    ap.add_argument("--cycles", type=int, default=1000)
    ap.add_argument("--fd", action="store_true")
    a = ap.parse_args()
    out = {}

    net = canopen.Network()
    net.connect(interface="socketcan", channel=a.iface, fd=a.fd)
    node = BaseNode402(a.node, a.eds)
    net.add_node(node)
    # QEMU emulation is slow: generous SDO timeout; no retries hide nothing (each request
    # is answered or aborted by the server).
    node.sdo.RESPONSE_TIMEOUT = 3.0
    od = node.object_dictionary
    try:
        # 1. Identity.
        out["device_type"] = node.sdo[0x1000].raw
        out["identity"] = [node.sdo[0x1018][s].raw for s in range(1, 5)]
        out["statusword"] = node.sdo[0x6041].raw
        out["device_name"] = node.sdo[0x1008].raw
        out["eds_vendor"] = od.device_information.vendor_number
        out["eds_product"] = od.device_information.product_number

        # 2. Every readable object against the EDS.
        compared, process, mismatches, uploaded = 0, 0, [], []
        for obj in od.values():
            members = [obj] if isinstance(obj, canopen.objectdictionary.ODVariable) else list(obj.values())
            for var in members:
                if "r" not in var.access_type and var.access_type != "const":
                    continue
                raw = node.sdo.upload(var.index, var.subindex)
                uploaded.append([var.index, var.subindex])
                value = var.decode_raw(raw)
                if var.pdo_mappable and var.access_type == "ro":
                    # A process value: it is what the drive measures now.
                    process += 1
                    size = {1: 1, 2: 1, 3: 2, 4: 4, 5: 1, 6: 2, 7: 4, 8: 4}.get(var.data_type)
                    if size is not None and len(raw) != size:
                        mismatches.append([hex(var.index), var.subindex, "size", len(raw)])
                    continue
                compared += 1
                if value != var.default:
                    mismatches.append([hex(var.index), var.subindex, repr(value), repr(var.default)])
        out["compared"] = compared
        out["process_values"] = process
        out["mismatches"] = mismatches
        out["uploaded"] = uploaded

        # 3. Error cases.
        out["abort_write_read_only"] = abort_code(lambda: node.sdo.download(0x1000, 0, b"\x01\x00\x00\x00"))
        out["abort_unknown_index"] = abort_code(lambda: node.sdo.upload(0x5FFF, 0))
        out["abort_unknown_sub"] = abort_code(lambda: node.sdo.upload(0x1018, 9))
        out["abort_wrong_length"] = abort_code(lambda: node.sdo.download(0x6040, 0, b"\x06"))
        out["abort_out_of_range"] = abort_code(lambda: node.sdo.download(0x6060, 0, b"\x01"))

        # 4. Segmented download.
        label = "left front wheel pan, 25 kN"
        node.sdo[0x2100].raw = label
        out["segmented_download"] = node.sdo[0x2100].raw == label

        # 5. PDO configuration.
        node.tpdo.read()
        node.rpdo.read()

        def maps(pdos):
            return [
                {"cob_id": m.cob_id, "enabled": m.enabled, "trans_type": m.trans_type,
                 "map": [[v.index, v.subindex, v.length] for v in m.map]}
                for m in pdos.map.values()
            ]

        out["tpdo"] = maps(node.tpdo)
        out["rpdo"] = maps(node.rpdo)

        # 6. CiA 402 by SDO (no PDO pointers set up: controlword and statusword go by SDO).
        node.op_mode = "CYCLIC SYNCHRONOUS POSITION"
        out["op_mode"] = node.op_mode
        walk = []
        for target in ["READY TO SWITCH ON", "SWITCHED ON", "OPERATION ENABLED"]:
            node.state = target
            walk.append([target, node.sdo[0x6041].raw])
        out["walk"] = walk
        out["state"] = node.state

        # 7. Stepped CSP stream.
        x0 = node.sdo[0x6064].raw
        rpdo = node.rpdo[1]
        tpdo = node.tpdo[1]
        names_r = {(v.index, v.subindex): v for v in rpdo.map}
        names_t = {(v.index, v.subindex): v for v in tpdo.map}
        e2e_r = (0x2000, 0) in names_r
        if (0x6064, 0) in names_t:
            pos_var, pos_lsb_inc = names_t[(0x6064, 0)], 1
        else:
            pos_var, pos_lsb_inc = names_t[(0x2010, 0)], 10  # 10 µm = 10 increments
        node.nmt.state = "OPERATIONAL"
        amp_inc, freq_hz = 2000, 2.0  # 2 mm at 2 Hz, 1 increment = 1 µm
        sp, fb, sw, missed = [], [], [], 0
        counter = 0
        # The TPDO may arrive before a wait would start: a callback records it and sets an
        # event that is cleared before each SYNC.
        got = threading.Event()
        last = {}

        def on_tpdo(m):
            last["pos"] = pos_var.raw * pos_lsb_inc
            last["sw"] = names_t[(0x6041, 0)].raw
            got.set()

        tpdo.add_callback(on_tpdo)
        for k in range(a.cycles):
            target = x0 + int(round(amp_inc * math.sin(2 * math.pi * freq_hz * k / 1000.0)))
            names_r[(0x6040, 0)].raw = 0x0F
            names_r[(0x607A, 0)].raw = target
            if e2e_r:
                names_r[(0x2001, 0)].raw = counter
                data = bytes(rpdo.data)
                names_r[(0x2000, 0)].raw = crc8_sae_j1850(rpdo.cob_id.to_bytes(2, "little") + data[1:])
                counter = (counter + 1) % 15
            got.clear()
            rpdo.transmit()
            net.sync.transmit(k % 240 + 1)
            if not got.wait(timeout=2.0):
                missed += 1
                continue
            sp.append(target)
            fb.append(last["pos"])
            sw.append(last["sw"])
        out["x0"] = x0
        out["setpoints_inc"] = sp
        out["feedback_inc"] = fb
        out["statuswords"] = sw
        out["missed_tpdo"] = missed
        out["e2e_rpdo"] = e2e_r

        # 8. NMT stop, then start: a CiA 301 node stopped keeps its heartbeat (state 0x04)
        # and answers neither PDO nor SDO; started again it resumes. The drive is stepped
        # (SYNC is its clock, heartbeats included): SYNCs go on while it is stopped.
        hb_states = []

        def on_hb(can_id, data, timestamp):
            if data:
                hb_states.append(data[0])

        net.subscribe(0x700 + a.node, on_hb)
        node.nmt.state = "STOPPED"
        time.sleep(0.1)
        stopped_tpdos = 0
        for k in range(300):
            got.clear()
            rpdo.transmit()
            net.sync.transmit(k % 240 + 1)
            if got.wait(timeout=0.01):
                stopped_tpdos += 1
        out["stopped_tpdos"] = stopped_tpdos
        out["stopped_heartbeats"] = list(hb_states)
        node.sdo.RESPONSE_TIMEOUT = 1.0
        try:
            node.sdo[0x6041].raw
            out["stopped_sdo"] = "answered"
        except canopen.SdoCommunicationError:
            out["stopped_sdo"] = "timeout"
        del hb_states[:]
        node.nmt.state = "OPERATIONAL"
        time.sleep(0.1)
        # Resumed: the stream goes on from where the rod is, every SYNC answered.
        x1 = pos_var.raw * pos_lsb_inc
        sp2, fb2, missed2 = [], [], 0
        for k in range(200):
            target = x1 + int(round(500 * math.sin(2 * math.pi * 5.0 * k / 1000.0)))
            names_r[(0x6040, 0)].raw = 0x0F
            names_r[(0x607A, 0)].raw = target
            if e2e_r:
                names_r[(0x2001, 0)].raw = counter
                data = bytes(rpdo.data)
                names_r[(0x2000, 0)].raw = crc8_sae_j1850(rpdo.cob_id.to_bytes(2, "little") + data[1:])
                counter = (counter + 1) % 15
            got.clear()
            rpdo.transmit()
            net.sync.transmit(k % 240 + 1)
            if not got.wait(timeout=2.0):
                missed2 += 1
                continue
            sp2.append(target)
            fb2.append(last["pos"])
        node.sdo.RESPONSE_TIMEOUT = 3.0
        out["resumed_statusword"] = node.sdo[0x6041].raw
        out["resumed_setpoints_inc"] = sp2
        out["resumed_feedback_inc"] = fb2
        out["resumed_missed_tpdo"] = missed2
        out["resumed_heartbeats"] = list(hb_states)
    finally:
        try:
            # Broadcast: every drive stopped (the actuators process waits for the next test).
            net.nmt.state = "STOPPED"
        except Exception:
            pass
        time.sleep(0.2)
        net.disconnect()
    json.dump(out, sys.stdout)
    print()


if __name__ == "__main__":
    main()
