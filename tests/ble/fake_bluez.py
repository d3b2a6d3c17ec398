#!/usr/bin/python3
"""A stand-in for BlueZ on a private D-Bus bus, for marg-recv --ble's tests (this machine has
no Bluetooth radio and no vhci). It owns org.bluez and serves the objects and calls a GATT
central uses, shaped as BlueZ 5 shows them (doc/org.bluez.Adapter.rst, Device.rst,
GattService.rst, GattCharacteristic.rst):

  /                                   org.freedesktop.DBus.ObjectManager (GetManagedObjects,
                                      InterfacesAdded, InterfacesRemoved)
  /org/bluez/hci0                     Adapter1: SetDiscoveryFilter, StartDiscovery, StopDiscovery
  /org/bluez/hci0/dev_XX_..._XX       Device1: Connect, Disconnect; Connected, ServicesResolved
  …/service000c                       GattService1: UUID, Device, Primary
  …/service000c/char000d, char0010    GattCharacteristic1: UUID, Service, Flags, MTU, Value,
                                      Notifying; StartNotify, StopNotify, WriteValue

The device appears (InterfacesAdded) a moment after StartDiscovery, unless --never-appear.
Once the central calls StartNotify, the bytes of --stream (node-sim's binary output) are sent
as PropertiesChanged("Value") notifications of --chunk bytes each. --drop-at B disconnects
after byte B (mid-frame when B is not a frame boundary) and skips --skip bytes (what the node
sent while the link was down) before the next subscription. Every call and every write goes
to --log, one line each:
  CALL <member> [args]     WRITE <char path> type=<type> <hex>     SENT notifications=N bytes=B
  COMMAND req=N text=T     (a whole, good command frame among the writes, docs/protocol.md
                           section 11; with --reply it is answered "ok" by a reply frame,
                           notified at the next frame boundary of the replayed stream, or at
                           once when the stream is over; --answer gives a command another
                           reason code and text, as a node's answer would carry)
"""

import argparse
import sys

import dbus
import dbus.service
from dbus.mainloop.glib import DBusGMainLoop
from gi.repository import GLib

BLUEZ = "org.bluez"
OM = "org.freedesktop.DBus.ObjectManager"
PROPS = "org.freedesktop.DBus.Properties"
ADAPTER = "org.bluez.Adapter1"
DEVICE = "org.bluez.Device1"
SERVICE = "org.bluez.GattService1"
CHAR = "org.bluez.GattCharacteristic1"

NUS = "6e400001-b5a3-f393-e0a9-e50e24dcca9e"
NUS_RX = "6e400002-b5a3-f393-e0a9-e50e24dcca9e"  # the central writes here (by the profile)
NUS_TX = "6e400003-b5a3-f393-e0a9-e50e24dcca9e"  # notifies (by the profile)
HM10 = "0000ffe0-0000-1000-8000-00805f9b34fb"
HM10_CHAR = "0000ffe1-0000-1000-8000-00805f9b34fb"


def crc16_ccitt_false(data):
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def cobs_decode(data):
    out, i = bytearray(), 0
    while i < len(data):
        code = data[i]
        if code == 0 or i + code > len(data):
            return None
        out += data[i + 1:i + code]
        i += code
        if code != 0xFF and i < len(data):
            out.append(0)
    return bytes(out)


def cobs_encode(data):
    out, block = bytearray(), bytearray()
    for b in data:
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(b)
            if len(block) == 254:
                out += b"\xff" + block
                block = bytearray()
    out += bytes([len(block) + 1]) + block
    return bytes(out)


class Log:
    def __init__(self, path):
        self.f = open(path, "a", buffering=1) if path else sys.stderr

    def __call__(self, line):
        self.f.write(line + "\n")
        self.f.flush()


class Obj(dbus.service.Object):
    """An object with properties per interface and org.freedesktop.DBus.Properties."""

    def __init__(self, bus, path, props):
        super().__init__(bus, path)
        self.path = path
        self.props = props  # {interface: {name: value}}

    def set(self, iface, changed):
        self.props[iface].update(changed)
        self.PropertiesChanged(iface, dbus.Dictionary(changed, signature="sv"), dbus.Array([], signature="s"))

    @dbus.service.method(PROPS, in_signature="ss", out_signature="v")
    def Get(self, iface, name):
        return self.props[iface][name]

    @dbus.service.method(PROPS, in_signature="s", out_signature="a{sv}")
    def GetAll(self, iface):
        return dbus.Dictionary(self.props.get(iface, {}), signature="sv")

    @dbus.service.signal(PROPS, signature="sa{sv}as")
    def PropertiesChanged(self, iface, changed, invalidated):
        pass


class Root(dbus.service.Object):
    def __init__(self, bus, bluez):
        super().__init__(bus, "/")
        self.bluez = bluez

    @dbus.service.method(OM, out_signature="a{oa{sa{sv}}}")
    def GetManagedObjects(self):
        return dbus.Dictionary({dbus.ObjectPath(o.path): o.props for o in self.bluez.exported()}, signature="oa{sa{sv}}")

    @dbus.service.signal(OM, signature="oa{sa{sv}}")
    def InterfacesAdded(self, path, ifaces):
        pass

    @dbus.service.signal(OM, signature="oas")
    def InterfacesRemoved(self, path, ifaces):
        pass


class Adapter(Obj):
    def __init__(self, bus, bluez):
        super().__init__(bus, "/org/bluez/hci0", {ADAPTER: {
            "Address": dbus.String("00:AA:01:00:00:23"), "Name": dbus.String("stand-in"),
            "Powered": dbus.Boolean(bluez.args.powered), "Discovering": dbus.Boolean(False)}})
        self.bluez = bluez

    @dbus.service.method(ADAPTER, in_signature="a{sv}")
    def SetDiscoveryFilter(self, f):
        self.bluez.log("CALL SetDiscoveryFilter " + " ".join("%s=%s" % (k, v) for k, v in sorted(f.items())))

    @dbus.service.method(ADAPTER)
    def StartDiscovery(self):
        self.bluez.log("CALL StartDiscovery")
        self.set(ADAPTER, {"Discovering": dbus.Boolean(True)})
        if not self.bluez.args.never_appear and not self.bluez.device_added:
            GLib.timeout_add(int(self.bluez.args.appear_after * 1000), self.bluez.add_device)

    @dbus.service.method(ADAPTER)
    def StopDiscovery(self):
        self.bluez.log("CALL StopDiscovery")
        self.set(ADAPTER, {"Discovering": dbus.Boolean(False)})


class Device(Obj):
    def __init__(self, bus, bluez, path):
        a = bluez.args
        super().__init__(bus, path, {DEVICE: {
            "Address": dbus.String(a.address), "Name": dbus.String(a.name), "Alias": dbus.String(a.name),
            "Adapter": dbus.ObjectPath("/org/bluez/hci0"), "Connected": dbus.Boolean(False),
            "ServicesResolved": dbus.Boolean(False), "RSSI": dbus.Int16(-60),
            "UUIDs": dbus.Array([], signature="s")}})
        self.bluez = bluez

    @dbus.service.method(DEVICE)
    def Connect(self):
        self.bluez.log("CALL Connect")
        self.set(DEVICE, {"Connected": dbus.Boolean(True)})
        # Services resolve a little after the connection (as BlueZ reports them).
        GLib.timeout_add(30, self.bluez.resolve)

    @dbus.service.method(DEVICE)
    def Disconnect(self):
        self.bluez.log("CALL Disconnect")
        self.bluez.drop_link()


class Service(Obj):
    def __init__(self, bus, path, uuid, device):
        super().__init__(bus, path, {SERVICE: {
            "UUID": dbus.String(uuid), "Device": dbus.ObjectPath(device), "Primary": dbus.Boolean(True)}})


class Char(Obj):
    def __init__(self, bus, bluez, path, uuid, service, flags):
        super().__init__(bus, path, {CHAR: {
            "UUID": dbus.String(uuid), "Service": dbus.ObjectPath(service),
            "Flags": dbus.Array(flags, signature="s"), "MTU": dbus.UInt16(bluez.args.mtu),
            "Value": dbus.Array([], signature="y"), "Notifying": dbus.Boolean(False)}})
        self.bluez = bluez

    @dbus.service.method(CHAR)
    def StartNotify(self):
        self.bluez.log("CALL StartNotify " + self.path)
        if "notify" not in self.props[CHAR]["Flags"]:
            raise dbus.exceptions.DBusException("not notifiable", name="org.bluez.Error.NotSupported")
        self.set(CHAR, {"Notifying": dbus.Boolean(True)})
        self.bluez.start_replay(self)

    @dbus.service.method(CHAR)
    def StopNotify(self):
        self.bluez.log("CALL StopNotify " + self.path)
        self.set(CHAR, {"Notifying": dbus.Boolean(False)})
        self.bluez.replaying = None

    @dbus.service.method(CHAR, in_signature="aya{sv}")
    def WriteValue(self, value, options):
        t = str(options.get("type", "request"))
        self.bluez.log("WRITE %s type=%s %s" % (self.path, t, bytes(value).hex()))
        if len(value) > self.bluez.args.mtu - 3:
            raise dbus.exceptions.DBusException("too long", name="org.bluez.Error.InvalidValueLength")
        self.bluez.downlink(bytes(value))


class Bluez:
    def __init__(self, args, bus):
        self.args = args
        self.bus = bus
        self.log = Log(args.log)
        self.data = open(args.stream, "rb").read() if args.stream else b""
        if args.bytes:
            self.data = self.data[:args.bytes]
        self.pos = 0
        self.dropped = False
        self.sent = 0
        self.sent_bytes = 0
        self.replaying = None
        self.rx = b""          # downlink bytes not yet ended by 0x00
        self.replies = []      # reply frames waiting for a frame boundary
        self.held = None       # the notifying characteristic while --wait-command holds the stream
        self.notify_char = None  # the characteristic being notified (replies after the stream)
        self.root = Root(bus, self)
        self.adapter = Adapter(bus, self)
        self.device = None
        self.device_added = False
        self.gatt = []
        self.dev_path = "/org/bluez/hci0/dev_" + args.address.upper().replace(":", "_")
        if args.cached:
            self.add_device()

    def exported(self):
        objs = [self.adapter]
        if self.device_added:
            objs.append(self.device)
        return objs + self.gatt

    def add_device(self):
        if self.device_added:
            return False
        self.device = Device(self.bus, self, self.dev_path)
        self.device_added = True
        self.root.InterfacesAdded(self.dev_path, self.device.props)
        self.log("DEVICE appeared " + self.dev_path)
        return False

    def make_gatt(self):
        svc = self.dev_path + "/service000c"
        p = self.args.profile
        if p == "hm10":
            specs = [(svc, HM10, [(svc + "/char000d", HM10_CHAR, ["read", "write-without-response", "notify"])])]
        elif p == "nus-swapped":  # the roles on the other UUIDs (a vendor's swap)
            specs = [(svc, NUS, [(svc + "/char000d", NUS_RX, ["notify"]),
                                 (svc + "/char0010", NUS_TX, ["write-without-response", "write"])])]
        elif p == "none":
            specs = [(svc, "0000180f-0000-1000-8000-00805f9b34fb", [])]
        else:
            specs = [(svc, NUS, [(svc + "/char000d", NUS_RX, ["write-without-response", "write"]),
                                 (svc + "/char0010", NUS_TX, ["notify"])])]
        out = []
        for spath, suuid, chars in specs:
            out.append(Service(self.bus, spath, suuid, self.dev_path))
            for cpath, cuuid, flags in chars:
                out.append(Char(self.bus, self, cpath, cuuid, spath, flags))
        return out

    def resolve(self):
        if not self.device.props[DEVICE]["Connected"]:
            return False
        if not self.gatt:
            self.gatt = self.make_gatt()
            for o in self.gatt:
                self.root.InterfacesAdded(o.path, o.props)
        self.device.set(DEVICE, {"ServicesResolved": dbus.Boolean(True)})
        return False

    def drop_link(self):
        """The radio link went away: notifications stop, services go, the device stays."""
        self.replaying = None
        for o in self.gatt:
            o.remove_from_connection()
            self.root.InterfacesRemoved(o.path, dbus.Array(list(o.props.keys()), signature="s"))
        self.gatt = []
        self.device.set(DEVICE, {"ServicesResolved": dbus.Boolean(False), "Connected": dbus.Boolean(False)})
        self.log("SENT notifications=%d bytes=%d" % (self.sent, self.sent_bytes))

    def downlink(self, data):
        self.rx += data
        while b"\x00" in self.rx:
            chunk, self.rx = self.rx.split(b"\x00", 1)
            frame = cobs_decode(chunk) if chunk else None
            if not frame or len(frame) < 6 or frame[0] != 0x10 or crc16_ccitt_false(frame) != 0:
                self.log("BADFRAME %s" % chunk.hex())
                continue
            req = frame[2] | frame[3] << 8
            text = frame[4:-2].decode("ascii", "replace")
            self.log("COMMAND req=%d text=%s" % (req, text))
            if self.args.reply:
                reason, answer = 0, text
                for a in self.args.answer:  # --answer CMD=REASON:TEXT: a node-shaped answer
                    cmd, _, rest = a.partition("=")
                    if cmd == text:
                        code, _, answer = rest.partition(":")
                        reason = int(code)
                body = bytes([0x11, 1, frame[2], frame[3], reason]) + answer.encode()
                crc = crc16_ccitt_false(body)
                self.replies.append(cobs_encode(body + bytes([crc >> 8, crc & 0xFF])) + b"\x00")
            if self.held is not None:  # --wait-command: the stream starts now, after the reply
                char, self.held = self.held, None
                self.start_replay(char)
            elif self.args.reply and self.replaying is None and self.notify_char is not None and \
                    self.pos >= len(self.data):
                # the stream is over: the reply goes out on its own
                self.replaying = self.notify_char
                GLib.idle_add(self.replay_step, self.notify_char)

    def start_replay(self, char):
        self.notify_char = char
        if self.args.wait_command and not self.replies and self.pos == 0:
            self.held = char
            return
        self.replaying = char
        GLib.idle_add(self.replay_step, char)

    def replay_step(self, char):
        if self.replaying is not char:
            return False
        a = self.args
        for _ in range(32):  # a burst, then back to the main loop (calls stay answered)
            if self.replies and (self.pos == 0 or self.data[self.pos - 1] == 0):
                # A reply goes out between two sample frames, as the node's UART would send it.
                reply = self.replies.pop(0)
                for k in range(0, len(reply), a.chunk):
                    piece = reply[k:k + a.chunk]
                    char.PropertiesChanged(CHAR, dbus.Dictionary({"Value": dbus.Array(piece, signature="y")},
                                                                  signature="sv"), dbus.Array([], signature="s"))
                    self.sent += 1
                    self.sent_bytes += len(piece)
                self.log("REPLIED")
                continue
            end = min(self.pos + a.chunk, len(self.data))
            nul = self.data.find(b"\x00", self.pos, end)
            if self.replies and nul >= 0:
                end = nul + 1  # cut at the frame's end, the reply follows
            if a.drop_at and not self.dropped and self.pos < a.drop_at <= end:
                end = a.drop_at
            if end <= self.pos:
                self.log("SENT notifications=%d bytes=%d" % (self.sent, self.sent_bytes))
                self.log("REPLAY done")
                self.replaying = None
                return False
            piece = self.data[self.pos:end]
            char.props[CHAR]["Value"] = dbus.Array(piece, signature="y")
            char.PropertiesChanged(CHAR, dbus.Dictionary({"Value": dbus.Array(piece, signature="y")}, signature="sv"),
                                   dbus.Array([], signature="s"))
            self.sent += 1
            self.sent_bytes += len(piece)
            self.pos = end
            if a.drop_at and not self.dropped and self.pos == a.drop_at:
                self.dropped = True
                self.pos += a.skip
                self.log("DROP at %d, skipping %d" % (a.drop_at, a.skip))
                self.drop_link()
                return False
        return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bus", required=True, help="the private bus address")
    ap.add_argument("--stream", help="bytes to notify (node-sim --serial-file FILE output)")
    ap.add_argument("--bytes", type=int, default=0, help="only the first N bytes of --stream")
    ap.add_argument("--name", default="MARG-1")
    ap.add_argument("--address", default="C0:FF:EE:00:00:01")
    ap.add_argument("--profile", choices=["nus", "nus-swapped", "hm10", "none"], default="nus")
    ap.add_argument("--chunk", type=int, default=20, help="bytes per notification (ATT MTU 23 − 3)")
    ap.add_argument("--mtu", type=int, default=23)
    ap.add_argument("--appear-after", type=float, default=0.2, help="s after StartDiscovery")
    ap.add_argument("--never-appear", action="store_true")
    ap.add_argument("--cached", action="store_true", help="the device object exists before any scan")
    ap.add_argument("--powered", type=int, default=1)
    ap.add_argument("--drop-at", type=int, default=0)
    ap.add_argument("--skip", type=int, default=0)
    ap.add_argument("--reply", action="store_true", help="answer command frames with an ok reply")
    ap.add_argument("--answer", action="append", default=[], metavar="CMD=REASON:TEXT",
                    help="with --reply: answer the command CMD with reason code REASON and TEXT "
                         "(instead of ok and the command's own text)")
    ap.add_argument("--wait-command", action="store_true", help="start the stream only after a command frame")
    ap.add_argument("--log")
    ap.add_argument("--ready", help="file written once org.bluez is owned")
    args = ap.parse_args()

    DBusGMainLoop(set_as_default=True)
    bus = dbus.bus.BusConnection(args.bus)
    bluez = Bluez(args, bus)
    name = dbus.service.BusName(BLUEZ, bus, do_not_queue=True)
    assert name
    if args.ready:
        with open(args.ready, "w") as f:
            f.write("ready\n")
    GLib.MainLoop().run()


if __name__ == "__main__":
    main()
