const { loadMicroPython } = await import(process.argv[2]);
import fs from "fs";
const mp = await loadMicroPython({stdout: (l) => console.log(l), stderr: (l)=>console.log(l)});
mp.FS.mkdir("/palp_fw");
mp.FS.writeFile("/palp_fw/__init__.py", "");
mp.FS.writeFile("/palp_fw/codec.py", fs.readFileSync(process.argv[3] + "/codec.py"));
mp.FS.writeFile("/palp_fw/mavlink.py", fs.readFileSync(process.argv[3] + "/mavlink.py"));
mp.FS.writeFile("/golden.json", fs.readFileSync(process.argv[4]));
mp.runPython(`
import sys, json, gc
sys.path.insert(0, '/')
from palp_fw import codec, mavlink
import binascii
g = json.load(open('/golden.json'))
key = binascii.unhexlify(g['secret_key_hex'])
bad = 0
for v in g['vectors']:
    args = [x.encode() if isinstance(x, str) else x for x in v['args']]
    name = v['message'].lower()
    buf = bytearray(codec.MAX_PAYLOAD_LEN)
    n = getattr(codec, 'pack_' + name)(buf, 0, *args)
    if binascii.hexlify(buf[:n]).decode() != v['payload_hex']:
        bad += 1; print('payload', v['message'], v['kind'])
    for signed in (0, 1):
        p = mavlink.Packer(g['sysid'], g['compid']); p.seq = g['seq']
        if signed: p.set_key(key, g['link_id'], g['timestamp'])
        k = p.finish(v['id'], getattr(codec, 'pack_' + name)(p.buf, 10, *args))
        want = v['signed_packet_hex'] if signed else v['packet_hex']
        if binascii.hexlify(p.buf[:k]).decode() != want:
            bad += 1; print('packet', signed, v['message'], v['kind'])
print('vectors checked', len(g['vectors']), 'bad', bad)
# allocation check on the hot path
out = [0] * codec.SETPOINT6_NVALUES
fr = bytearray(64)
n = codec.pack_setpoint6(fr, 0, 7, [25000]*6, [1,-2,3,-4,5,-6], [0]*6, 3, 0, [16384,0,0,0,0,0], 100, 7)
tl = bytearray(64); link=[25000]*6; pp=[20000]*6; w=[0]*3
codec.unpack_setpoint6(fr, n, out); codec.pack_telemetry6(tl, 0, 123, 1, 1, 1, link, pp, pp, 3, w, w)
gc.collect(); gc.disable()
a = gc.mem_alloc()
for i in range(100):
    codec.unpack_setpoint6(fr, n, out)
    codec.unpack_setpoint6(fr, 20, out)
    codec.pack_telemetry6(tl, 0, 123, 1, 1, 1, link, pp, pp, 3, w, w)
b = gc.mem_alloc()
gc.enable()
print('hot path bytes allocated over 100 iterations:', b - a, out[:8])
# control plane, unsigned: packer, segmenter, reassembler, parser (no allocation per frame)
pk = mavlink.Packer(1, 1); seg = mavlink.Segmenter(False); rs = mavlink.Reassembler(False); ps = mavlink.Parser()
fr8 = bytearray(8)
def ctrl_once():
    k = pk.finish(codec.MSG_ID_PALP_HEARTBEAT, codec.pack_palp_heartbeat(pk.buf, 10, 1234, 1, 0, 0, 0, 2, 3))
    seg.start(pk.buf, k)
    r = 0
    while True:
        m = seg.next(fr8)
        if not m:
            break
        r = rs.feed(fr8, m, 0)
    return ps.parse(rs.buf, r)
ctrl_once()
gc.collect(); gc.disable()
a = gc.mem_alloc()
for i in range(50):
    mid = ctrl_once()
b = gc.mem_alloc()
gc.enable()
print('control plane bytes allocated over 50 packets:', b - a, mid)
`);
