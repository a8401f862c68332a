#!/usr/bin/env python3
"""Runs the pmstream pipeline over meshes and prints one JSON line per mesh (python3 only).

Usage: run_sweep.py [--meshtool DIR] BIN_DIR OUT_DIR MESH...

For each MESH: pmstream-build --json (extra arguments from $PM_BUILD_ARGS), pmstream-client
info, a full decode (checksum), decodes at about twice the base faces and at 1 face, and
draco_encoder -qp 14 -cl 7 for the size ratio (on the input if Draco reads its format, else on
the decoded full mesh: draco_from_decoded). BIN_DIR holds pmstream-build and pmstream-client,
or is a CMake build folder (server/pmstream-build, client/pmstream-client);
OUT_DIR gets the .pm, decoded and .drc files. --meshtool DIR (the folder of meshtool.py, e.g.
the shared mesh corpus's tools/) also reports max_dev_steps: the largest distance from a decoded
vertex to the nearest input vertex, in quantization steps (meshes up to 60000 vertices).
"""
import argparse, json, math, os, struct, subprocess, sys, time

parser = argparse.ArgumentParser(usage=__doc__.split('\n\n')[1].replace('Usage: ', ''))
parser.add_argument('--meshtool', metavar='DIR')
parser.add_argument('bindir')
parser.add_argument('outdir')
parser.add_argument('meshes', nargs='+')
args = parser.parse_args()
os.makedirs(args.outdir, exist_ok=True)


def tool(name, subdir):
    """BIN_DIR/NAME, or BIN_DIR/SUBDIR/NAME when BIN_DIR is a CMake build folder."""
    path = os.path.join(args.bindir, name)
    return path if os.path.exists(path) else os.path.join(args.bindir, subdir, name)


BUILD, CLIENT = tool('pmstream-build', 'server'), tool('pmstream-client', 'client')
EXTRA = os.environ.get('PM_BUILD_ARGS', '').split()
if args.meshtool:
    sys.path.insert(0, args.meshtool)
    import meshtool


def run(cmd, timeout=300):
    t = time.time()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        return p.returncode, p.stdout, p.stderr, time.time() - t
    except subprocess.TimeoutExpired:
        return 'TIMEOUT', '', '', time.time() - t
    except OSError as e:  # e.g. draco_encoder not installed
        return 'NOT RUN', '', str(e), time.time() - t


def read_ply_positions(path):
    """Positions of a binary PLY as pmstream-client decode writes it (float x y z first)."""
    with open(path, 'rb') as f:
        data = f.read()
    end = data.index(b'end_header\n') + len(b'end_header\n')
    nv = int(data[:end].decode().split('element vertex ')[1].split()[0])
    return struct.unpack_from('<%df' % (3 * nv), data, end)


def max_dev(decoded, inp_path, step):
    """Max distance from a decoded vertex to its nearest input vertex (grid hash), in steps."""
    try:
        V = meshtool.read(inp_path).V
    except Exception as e:
        return 'n/a (%s)' % e
    cell = max(step * 4, 1e-30)
    grid = {}
    for v in V:
        if all(math.isfinite(c) for c in v):
            grid.setdefault(tuple(int(math.floor(c / cell)) for c in v), []).append(v)
    worst = 0.0
    for i in range(0, len(decoded), 3):
        p = decoded[i:i + 3]
        k = tuple(int(math.floor(c / cell)) for c in p)
        best = math.inf
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    for v in grid.get((k[0] + dx, k[1] + dy, k[2] + dz), ()):
                        best = min(best, math.dist(p, v))
        worst = max(worst, best)
    return worst / step


for path in args.meshes:
    name = os.path.basename(path)
    stem = os.path.join(args.outdir, name.replace('.', '_'))
    pm = stem + '.pm'
    row = {'model': name}
    # peak_memory_bytes is the build's own peak (VmHWM), so running it straight from this
    # process is fine.
    rc, out, err, secs = run([BUILD, path, '-o', pm, '--json'] + EXTRA)
    row['build_rc'] = rc
    row['build_wall'] = round(secs, 2)
    if rc != 0:
        row['build_err'] = (err.strip() or out.strip())[-300:]
        print(json.dumps(row), flush=True)
        continue
    b = json.loads(out)
    row.update({k: b.get(k) for k in ('input_faces', 'cleaned_faces', 'base_faces', 'vsplits', 'bytes',
                                       'peak_memory_bytes', 'seconds', 'quantization_step')})
    row['clean'] = {k: v for k, v in b.get('clean', {}).items() if v}
    row['B_per_face'] = round(b['peak_memory_bytes'] / max(b['input_faces'], 1))
    if err.strip():
        row['build_stderr'] = err.strip()[-300:]
    rc, out, err, _ = run([CLIENT, 'info', pm, '--json'])
    row['info_rc'] = rc
    if rc == 0:
        row['info_complete'] = json.loads(out).get('complete')
    else:
        row['info_err'] = err.strip()[-300:]
    full = stem + '-full.ply'
    rc, out, err, secs = run([CLIENT, 'decode', pm, '-o', full])
    row['decode_rc'] = rc
    row['decode_s'] = round(secs, 2)
    row['decode_msg'] = (out + err).strip()[-200:]
    row['checksum_ok'] = 'checksum ok' in out + err
    if rc == 0:
        dec = read_ply_positions(full)
        row['decoded_vertices'] = len(dec) // 3
        if args.meshtool and len(dec) // 3 <= 60000 and b.get('quantization_step'):
            row['max_dev_steps'] = max_dev(dec, path, b['quantization_step'])
    n = max(4, (b.get('base_faces') or 100) * 2)
    rc, out, err, _ = run([CLIENT, 'decode', pm, '--faces', str(n), '-o', stem + '-lod.ply'])
    row['lod_rc'] = rc
    row['lod_msg'] = (out + err).strip()[-160:]
    rc, out, err, _ = run([CLIENT, 'decode', pm, '--faces', '1', '-o', stem + '-lod1.ply'])
    row['lod1_rc'] = rc
    row['lod1_msg'] = (out + err).strip()[-160:]
    # Draco reference: draco_encoder reads PLY, OBJ and STL; other inputs go through the decode.
    draco_in = path if os.path.splitext(path)[1].lower() in ('.ply', '.obj', '.stl') else full
    if draco_in == path or row['decode_rc'] == 0:
        drc = stem + '.drc'
        rc, out, err, _ = run(['draco_encoder', '-qp', '14', '-cl', '7', '-i', draco_in, '-o', drc])
        if rc == 0:
            row['draco_bytes'] = os.path.getsize(drc)
            row['draco_from_decoded'] = draco_in != path
            row['ratio'] = round(b['bytes'] / row['draco_bytes'], 2)
        else:
            row['draco_err'] = (out + err).strip()[-200:]
    print(json.dumps(row), flush=True)
