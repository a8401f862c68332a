#!/usr/bin/env python3
"""Synthetic odd-case meshes for the pmstream sweep (deterministic, python3 only).

Usage: gen_odd.py OUTDIR [CASE...]   (no CASE: all of them; --help lists the cases)
"""
import base64, json, math, os, struct, sys


def write_ply(path, V, F):
    with open(path, 'wb') as f:
        f.write(('ply\nformat binary_little_endian 1.0\nelement vertex %d\n'
                 'property float x\nproperty float y\nproperty float z\n'
                 'element face %d\nproperty list uchar int vertex_indices\nend_header\n'
                 % (len(V), len(F))).encode())
        f.write(b''.join(struct.pack('<3f', *v) for v in V))
        f.write(b''.join(struct.pack('<B%di' % len(t), len(t), *t) for t in F))


def grid(n, m, fn):
    """(n+1) x (m+1) grid of vertices fn(u, v) for u, v in [0,1], 2 n m triangles."""
    V = [fn(i / n, j / m) for j in range(m + 1) for i in range(n + 1)]
    F = []
    for j in range(m):
        for i in range(n):
            a = j * (n + 1) + i
            b, c, d = a + 1, a + n + 1, a + n + 2
            F += [(a, b, d), (a, d, c)]
    return V, F


def closed_box_grid(n, sx, sy, sz, ox=0.0, oy=0.0, oz=0.0, detail=None):
    """A closed box of size sx sy sz made of 6 n x n grids (welded by exact positions)."""
    V, F, idx = [], [], {}

    def vid(p):
        k = tuple(p)
        if k not in idx:
            idx[k] = len(V)
            V.append(p)
        return idx[k]

    # faces: (axis fixed, value, orientation)
    for axis in range(3):
        for side in (0, 1):
            for j in range(n):
                for i in range(n):
                    quad = []
                    for (di, dj) in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        u, v = (i + di) / n, (j + dj) / n
                        p = [0.0, 0.0, 0.0]
                        a1, a2 = (axis + 1) % 3, (axis + 2) % 3
                        p[axis] = float(side)
                        p[a1] = u
                        p[a2] = v
                        quad.append(vid(tuple(p)))
                    if side == 0:
                        quad = quad[::-1]
                    F += [(quad[0], quad[1], quad[2]), (quad[0], quad[2], quad[3])]
    s = (sx, sy, sz)
    o = (ox, oy, oz)
    V = [tuple(o[a] + s[a] * p[a] for a in range(3)) for p in V]
    return V, F


# 1. thin plate: 1 x 1 x 1e-4, closed: top and bottom 80 x 80 grids (wavy top), sides one row
#    of quads tall (12800 + 12800 + 640 faces)
def plate_mesh(n, t, wave):
    V, F = [], []
    for k, z0 in ((0, 0.0), (1, t)):
        for j in range(n + 1):
            for i in range(n + 1):
                x, y = i / n, j / n
                z = z0 + (wave * t * math.sin(9 * x) * math.cos(7 * y) if k == 1 else 0.0)
                V.append((x, y, z))
    m = (n + 1) * (n + 1)
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            b, c, d = a + 1, a + n + 1, a + n + 2
            F += [(a, d, b), (a, c, d)]                      # bottom, facing -z
            F += [(m + a, m + b, m + d), (m + a, m + d, m + c)]  # top, facing +z
    ring = [j * 0 + i for i in range(n)] + [n + j * (n + 1) for j in range(n)] + \
           [n * (n + 1) + n - i for i in range(n)] + [(n - j) * (n + 1) for j in range(n)]
    for k in range(len(ring)):
        a, b = ring[k], ring[(k + 1) % len(ring)]
        F += [(a, b, m + b), (a, m + b, m + a)]
    return V, F


def plate():
    write_ply(os.path.join(out, 'thin-plate.ply'), *plate_mesh(80, 1e-4, 0.2))
    write_ply(os.path.join(out, 'thin-plate-flat.ply'), *plate_mesh(80, 1e-4, 0.0))
    write_ply(os.path.join(out, 'plate-1e-3.ply'), *plate_mesh(80, 1e-3, 0.2))
    write_ply(os.path.join(out, 'plate-1e-2.ply'), *plate_mesh(80, 1e-2, 0.2))


# 2. huge bounding box, tiny detail: a bumpy sphere of radius 1 at 1e6 from the origin, plus a
#    tiny triangle near the origin -> the box is ~1e6 wide, detail at 1e-3 scale.
def sphere(nu, nv, r, c, bump=0.0):
    V = [(c[0], c[1], c[2] + r)]
    for j in range(1, nv):
        th = math.pi * j / nv
        for i in range(nu):
            ph = 2 * math.pi * i / nu
            rr = r * (1 + bump * math.sin(13 * ph) * math.sin(11 * th))
            V.append((c[0] + rr * math.sin(th) * math.cos(ph), c[1] + rr * math.sin(th) * math.sin(ph),
                      c[2] + rr * math.cos(th)))
    V.append((c[0], c[1], c[2] - r))
    F = []
    last = len(V) - 1
    for i in range(nu):
        F.append((0, 1 + i, 1 + (i + 1) % nu))
    for j in range(nv - 2):
        for i in range(nu):
            a = 1 + j * nu + i
            b = 1 + j * nu + (i + 1) % nu
            c2, d = a + nu, b + nu
            F += [(a, c2, d), (a, d, b)]
    base = 1 + (nv - 2) * nu
    for i in range(nu):
        F.append((last, base + (i + 1) % nu, base + i))
    return V, F


def hugebox():
    V, F = sphere(200, 100, 1.0, (1.0e6, 2.0e6, -5.0e5), bump=0.01)
    V2, F2 = sphere(20, 10, 1.0, (0.0, 0.0, 0.0), bump=0.0)
    o = len(V)
    V += V2
    F += [tuple(o + i for i in t) for t in F2]
    write_ply(os.path.join(out, 'huge-bbox.ply'), V, F)


# 3. many components: 2000 separate tetrahedra and 1000 separate cubes (12 tris each)
def components():
    V, F = [], []
    for k in range(2000):
        x, y, z = (k % 20) * 2.0, ((k // 20) % 10) * 2.0, (k // 200) * 2.0
        o = len(V)
        V += [(x, y, z), (x + 1, y, z), (x, y + 1, z), (x, y, z + 1)]
        F += [(o, o + 2, o + 1), (o, o + 1, o + 3), (o, o + 3, o + 2), (o + 1, o + 2, o + 3)]
    for k in range(1000):
        Vc, Fc = closed_box_grid(1, 1, 1, 1, 50.0 + (k % 10) * 2, (k // 10 % 10) * 2.0, (k // 100) * 2.0)
        o = len(V)
        V += Vc
        F += [tuple(o + i for i in t) for t in Fc]
    write_ply(os.path.join(out, 'components-3000.ply'), V, F)


# 4. high-valence fan: a disc with one centre vertex of valence 5000 (open), plus
#    a closed variant (a cone + disc: two valence-5000 apexes)
def fan():
    n = 5000
    V = [(0.0, 0.0, 0.0)] + [(math.cos(2 * math.pi * i / n), math.sin(2 * math.pi * i / n), 0.0) for i in range(n)]
    F = [(0, 1 + i, 1 + (i + 1) % n) for i in range(n)]
    write_ply(os.path.join(out, 'fan-5000.ply'), V, F)
    V.append((0.0, 0.0, 0.5))
    F += [(n + 1, 1 + (i + 1) % n, 1 + i) for i in range(n)]
    write_ply(os.path.join(out, 'fan-cone-5000.ply'), V, F)


# 5. a grid with many zero-area and duplicate faces mixed in
def degenerate():
    V, F = grid(100, 100, lambda u, v: (u, v, 0.05 * math.sin(6 * u) * math.sin(5 * v)))
    n = len(F)
    extra = []
    for k in range(0, n, 2):
        a, b, c = F[k]
        extra.append((a, b, c))          # exact duplicate
        extra.append((c, b, a))          # duplicate, reversed
        extra.append((a, a, b))          # repeated index
    # collinear zero-area triangles along grid rows (three vertices on a line)
    for j in range(0, 100, 3):
        for i in range(0, 98, 5):
            a = j * 101 + i
            extra.append((a, a + 1, a + 2))
    # coincident vertices (distinct indices, same position) forming zero-area faces
    o = len(V)
    for k in range(500):
        p = V[k * 7]
        V += [p, p, p]
        extra.append((o + 3 * k, o + 3 * k + 1, o + 3 * k + 2))
    F = F + extra
    write_ply(os.path.join(out, 'degenerate-mix.ply'), V, F)


# 6. OBJ with quads and n-gons: a torus of quads, and the two caps of a cylinder as 64-gons,
#    plus pentagons; with vt/vn and negative indices in places
def obj_polys():
    lines = ['# quads and n-gons', 'o polys']
    nu, nv = 64, 24
    for j in range(nv):
        for i in range(nu):
            u, v = 2 * math.pi * i / nu, 2 * math.pi * j / nv
            lines.append('v %.6f %.6f %.6f' % ((2 + 0.6 * math.cos(v)) * math.cos(u),
                                               (2 + 0.6 * math.cos(v)) * math.sin(u), 0.6 * math.sin(v)))
    lines.append('vt 0 0')
    lines.append('vn 0 0 1')
    for j in range(nv):
        for i in range(nu):
            a = j * nu + i + 1
            b = j * nu + (i + 1) % nu + 1
            c = ((j + 1) % nv) * nu + (i + 1) % nu + 1
            d = ((j + 1) % nv) * nu + i + 1
            lines.append('f %d/1/1 %d/1/1 %d/1/1 %d/1/1' % (a, b, c, d))
    # a cylinder with 64-gon caps, separate component, negative indices
    m = 64
    for k in (0, 1):
        for i in range(m):
            a = 2 * math.pi * i / m
            lines.append('v %.6f %.6f %.6f' % (6 + math.cos(a), math.sin(a), 2.0 * k))
    # sides: quads, negative indices relative to the end (2m vertices just written)
    for i in range(m):
        a = -2 * m + i
        b = -2 * m + (i + 1) % m
        lines.append('f %d %d %d %d' % (a, b, b + m, a + m))
    lines.append('f ' + ' '.join(str(-2 * m + i) for i in reversed(range(m))))  # bottom cap
    lines.append('f ' + ' '.join(str(-m + i) for i in range(m)))  # top cap
    # a pentagon prism (pentagons + quads)
    for k in (0, 1):
        for i in range(5):
            a = 2 * math.pi * i / 5
            lines.append('v %.6f %.6f %.6f' % (-6 + math.cos(a), math.sin(a), 1.5 * k))
    for i in range(5):
        a, b = -10 + i, -10 + (i + 1) % 5
        lines.append('f %d %d %d %d' % (a, b, b + 5, a + 5))
    lines.append('f -6 -7 -8 -9 -10')
    lines.append('f -5 -4 -3 -2 -1')
    with open(os.path.join(out, 'polys.obj'), 'w') as f:
        f.write('\n'.join(lines) + '\n')


# 7. STL triangle soup, ASCII and binary, from a bumpy sphere (~20k faces)
def stl():
    V, F = sphere(120, 80, 10.0, (0, 0, 0), bump=0.02)

    def normal(t):
        a, b, c = (V[i] for i in t)
        u = [b[k] - a[k] for k in range(3)]
        w = [c[k] - a[k] for k in range(3)]
        n = (u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0])
        l = math.sqrt(sum(x * x for x in n)) or 1.0
        return tuple(x / l for x in n)

    with open(os.path.join(out, 'sphere-ascii.stl'), 'w') as f:
        f.write('solid sphere\n')
        for t in F:
            f.write('  facet normal %e %e %e\n    outer loop\n' % normal(t))
            for i in t:
                f.write('      vertex %e %e %e\n' % V[i])
            f.write('    endloop\n  endfacet\n')
        f.write('endsolid sphere\n')
    with open(os.path.join(out, 'sphere-binary.stl'), 'wb') as f:
        f.write(b'solid binary written by gen_odd.py'.ljust(80, b' '))
        f.write(struct.pack('<I', len(F)))
        for t in F:
            f.write(struct.pack('<3f', *normal(t)))
            for i in t:
                f.write(struct.pack('<3f', *V[i]))
            f.write(b'\0\0')


# 8. glTF (separate .bin and embedded data: URI) and GLB, with a node transform
def gltf():
    V, F = sphere(80, 40, 1.0, (0, 0, 0), bump=0.05)
    pos = b''.join(struct.pack('<3f', *v) for v in V)
    ind = b''.join(struct.pack('<3I', *t) for t in F)
    binary = pos + ind
    lo = [min(v[k] for v in V) for k in range(3)]
    hi = [max(v[k] for v in V) for k in range(3)]

    def doc(buffer):
        return {
            'asset': {'version': '2.0'},
            'scene': 0, 'scenes': [{'nodes': [0]}],
            'nodes': [{'mesh': 0, 'translation': [3, 0, 0], 'scale': [2, 2, 2]}],
            'meshes': [{'primitives': [{'attributes': {'POSITION': 0}, 'indices': 1, 'mode': 4}]}],
            'buffers': [buffer],
            'bufferViews': [{'buffer': 0, 'byteOffset': 0, 'byteLength': len(pos), 'target': 34962},
                            {'buffer': 0, 'byteOffset': len(pos), 'byteLength': len(ind), 'target': 34963}],
            'accessors': [{'bufferView': 0, 'componentType': 5126, 'count': len(V), 'type': 'VEC3',
                           'min': lo, 'max': hi},
                          {'bufferView': 1, 'componentType': 5125, 'count': 3 * len(F), 'type': 'SCALAR'}],
        }

    with open(os.path.join(out, 'sphere.bin'), 'wb') as f:
        f.write(binary)
    with open(os.path.join(out, 'sphere.gltf'), 'w') as f:
        json.dump(doc({'byteLength': len(binary), 'uri': 'sphere.bin'}), f)
    with open(os.path.join(out, 'sphere-embedded.gltf'), 'w') as f:
        json.dump(doc({'byteLength': len(binary),
                       'uri': 'data:application/octet-stream;base64,' + base64.b64encode(binary).decode()}), f)
    j = json.dumps(doc({'byteLength': len(binary)})).encode()
    j += b' ' * (-len(j) % 4)
    b = binary + b'\0' * (-len(binary) % 4)
    glb = struct.pack('<3I', 0x46546C67, 2, 12 + 8 + len(j) + 8 + len(b))
    glb += struct.pack('<2I', len(j), 0x4E4F534A) + j + struct.pack('<2I', len(b), 0x004E4942) + b
    with open(os.path.join(out, 'sphere.glb'), 'wb') as f:
        f.write(glb)


# 9. bad inputs: empty, header only, NaN vertex, out-of-range index, truncated
def bad():
    with open(os.path.join(out, 'bad-empty.ply'), 'wb'):
        pass
    V, F = grid(4, 4, lambda u, v: (u, v, 0.0))
    write_ply(os.path.join(out, 'bad-nan.ply'), V[:3] + [(float('nan'), 0.0, 0.0)] + V[4:], F)
    write_ply(os.path.join(out, 'bad-index.ply'), V, F + [(0, 1, 999)])
    write_ply(os.path.join(out, 'bad-trunc.ply'), V, F)
    with open(os.path.join(out, 'bad-trunc.ply'), 'rb+') as f:
        f.truncate(os.path.getsize(os.path.join(out, 'bad-trunc.ply')) - 7)
    with open(os.path.join(out, 'bad-noface.obj'), 'w') as f:
        f.write('v 0 0 0\nv 1 0 0\nv 0 1 0\n')
    with open(os.path.join(out, 'bad-allzero.obj'), 'w') as f:
        f.write('v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 3 2\n')
    with open(os.path.join(out, 'bad-point.obj'), 'w') as f:
        f.write('v 1 1 1\nv 1 1 1\nv 1 1 1\nf 1 2 3\n')


# 10. huge bounding box with tiny detail, all representable in float32: two bumpy unit spheres
#     1e4 apart and a 0.01-radius sphere (2k faces) half way (step at 14 bits: 0.61)
def hugebox2():
    V, F = [], []
    for c, r, nu, nv in (((0.0, 0.0, 0.0), 1.0, 100, 50), ((1e4, 0.0, 0.0), 1.0, 100, 50),
                         ((5e3, 0.0, 0.0), 0.01, 40, 26)):
        V2, F2 = sphere(nu, nv, r, c, bump=0.02)
        o = len(V)
        V += V2
        F += [tuple(o + i for i in t) for t in F2]
    write_ply(os.path.join(out, 'huge-bbox2.ply'), V, F)


# 11. scaled copies of a bumpy sphere: micro (1e-6), huge (1e6), extreme (1e30, 1e-30, 1e-40
#     subnormal floats), and offset far from the origin (1e3 + detail at 1e-3)
def scaled():
    V, F = sphere(100, 50, 1.0, (0, 0, 0), bump=0.02)
    for name, s, off in (('scale-1e-6', 1e-6, 0.0), ('scale-1e6', 1e6, 0.0), ('scale-1e30', 1e30, 0.0),
                         ('scale-1e-30', 1e-30, 0.0), ('scale-1e-40', 1e-40, 0.0),
                         ('offset-1e3', 1.0, 1e3)):
        write_ply(os.path.join(out, name + '.ply'), [(off + s * x, off + s * y, off + s * z) for x, y, z in V], F)


# 12. non-manifold and non-orientable: a book of 12 pages on one edge, 50 cones touching at one
#     vertex, a Moebius strip
def nonmanifold():
    V = [(0.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    F = []
    for p in range(12):
        a = 2 * math.pi * p / 12
        o = len(V)
        V += [(math.cos(a), math.sin(a), 0.0), (math.cos(a), math.sin(a), 1.0)]
        F += [(0, o, 1), (1, o, o + 1)]
    write_ply(os.path.join(out, 'book-12.ply'), V, F)
    V = [(0.0, 0.0, 0.0)]
    F = []
    for k in range(50):
        th = math.pi * (k + 0.5) / 50
        ph = 2.39996 * k
        d = (math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th))
        # an orthonormal frame around d
        u = (-d[1], d[0], 0.0) if abs(d[2]) < 0.9 else (0.0, -d[2], d[1])
        l = math.sqrt(sum(x * x for x in u)); u = tuple(x / l for x in u)
        w = (d[1] * u[2] - d[2] * u[1], d[2] * u[0] - d[0] * u[2], d[0] * u[1] - d[1] * u[0])
        o = len(V)
        m = 12
        for i in range(m):
            a = 2 * math.pi * i / m
            V.append(tuple(d[c] + 0.1 * (math.cos(a) * u[c] + math.sin(a) * w[c]) for c in range(3)))
        V.append(tuple(1.0 * d[c] for c in range(3)))  # cap centre
        for i in range(m):
            F += [(0, o + (i + 1) % m, o + i), (o + m, o + i, o + (i + 1) % m)]
    write_ply(os.path.join(out, 'cones-50-at-a-point.ply'), V, F)
    n, w = 200, 0.3
    V = []
    for i in range(n):
        t = 2 * math.pi * i / n
        for s in (-w, w):
            V.append(((1 + s * math.cos(t / 2)) * math.cos(t), (1 + s * math.cos(t / 2)) * math.sin(t),
                      s * math.sin(t / 2)))
    F = []
    for i in range(n):
        a, b = 2 * i, 2 * i + 1
        if i < n - 1:
            c, d = a + 2, b + 2
        else:
            c, d = 1, 0  # the half twist
        F += [(a, c, b), (b, c, d)]
    write_ply(os.path.join(out, 'moebius.ply'), V, F)


# 13. organized depth-image mesh (as PCL writes it): 160 x 120 grid, NaN for pixels without a
#     measurement (a disc hole and a border band), faces only between valid pixels
def organized():
    W, H = 160, 120
    V, valid = [], []
    for j in range(H):
        for i in range(W):
            ok = (i - 60) ** 2 + (j - 50) ** 2 > 15 ** 2 and 3 <= i < W - 3
            valid.append(ok)
            z = 2.0 + 0.2 * math.sin(i / 9.0) * math.cos(j / 7.0)
            V.append(((i - W / 2) / 200.0 * z, (j - H / 2) / 200.0 * z, z) if ok else (float('nan'),) * 3)
    F = []
    for j in range(H - 1):
        for i in range(W - 1):
            a, b, c, d = j * W + i, j * W + i + 1, (j + 1) * W + i, (j + 1) * W + i + 1
            if valid[a] and valid[b] and valid[d]:
                F.append((a, d, b))
            if valid[a] and valid[d] and valid[c]:
                F.append((a, c, d))
    write_ply(os.path.join(out, 'organized-nan.ply'), V, F)


# 14. STL variants: ASCII without the solid line, binary with a triangle count of 0
def stl_variants():
    V, F = sphere(60, 30, 1.0, (0, 0, 0), bump=0.03)
    with open(os.path.join(out, 'nosolid-ascii.stl'), 'w') as f:
        for t in F:
            f.write('facet normal 0 0 0\n outer loop\n')
            for i in t:
                f.write('  vertex %.7g %.7g %.7g\n' % V[i])
            f.write(' endloop\nendfacet\n')
    with open(os.path.join(out, 'count0-binary.stl'), 'wb') as f:
        f.write(b'solid streamed'.ljust(80, b' ') + struct.pack('<I', 0))
        for t in F:
            f.write(struct.pack('<3f', 0, 0, 0) + b''.join(struct.pack('<3f', *V[i]) for i in t) + b'\0\0')


# 15. GLBs that require extensions pmstream does not implement (must be refused by name)
def gltf_required():
    V = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    F = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    pos = b''.join(struct.pack('<3f', *v) for v in V)
    ind = b''.join(struct.pack('<3H', *t) for t in F)
    bin_ = pos + ind + b'\0\0'

    def doc(ext):
        return {'asset': {'version': '2.0'}, 'extensionsUsed': [ext], 'extensionsRequired': [ext],
                'meshes': [{'primitives': [{'attributes': {'POSITION': 0}, 'indices': 1}]}],
                'nodes': [{'mesh': 0}], 'scenes': [{'nodes': [0]}], 'buffers': [{'byteLength': len(bin_)}],
                'bufferViews': [{'buffer': 0, 'byteLength': len(pos)},
                                {'buffer': 0, 'byteOffset': len(pos), 'byteLength': len(ind)}],
                'accessors': [{'bufferView': 0, 'componentType': 5126, 'count': 4, 'type': 'VEC3'},
                              {'bufferView': 1, 'componentType': 5123, 'count': 12, 'type': 'SCALAR'}]}

    def glb(d):
        j = json.dumps(d).encode()
        j += b' ' * (-len(j) % 4)
        return (struct.pack('<3I', 0x46546C67, 2, 12 + 8 + len(j) + 8 + len(bin_)) +
                struct.pack('<2I', len(j), 0x4E4F534A) + j + struct.pack('<2I', len(bin_), 0x004E4942) + bin_)

    d = doc('EXT_meshopt_compression')  # as gltfpack -cc: views moved to a fallback buffer
    d['buffers'].append({'byteLength': len(bin_), 'extensions': {'EXT_meshopt_compression': {'fallback': True}}})
    for bv in d['bufferViews']:
        bv['extensions'] = {'EXT_meshopt_compression': {'buffer': 0, 'byteLength': bv['byteLength'],
                                                        'byteStride': 4, 'mode': 'ATTRIBUTES', 'count': 1}}
        bv['buffer'] = 1
    open(os.path.join(out, 'meshopt.glb'), 'wb').write(glb(d))
    open(os.path.join(out, 'instancing.glb'), 'wb').write(glb(doc('EXT_mesh_gpu_instancing')))


CASES = (gltf_required, organized, stl_variants, hugebox2, scaled, nonmanifold, plate, hugebox,
         components, fan, degenerate, obj_polys, stl, gltf, bad)
by_name = {fn.__name__: fn for fn in CASES}
if len(sys.argv) < 2 or sys.argv[1] in ('-h', '--help'):
    print(__doc__.strip() + '\ncases: ' + ' '.join(by_name))
    sys.exit(0 if len(sys.argv) >= 2 else 2)
out = sys.argv[1]  # every case writes its files here
os.makedirs(out, exist_ok=True)
unknown = [c for c in sys.argv[2:] if c not in by_name]
if unknown:
    sys.exit('gen_odd.py: unknown case %s (known: %s)' % (', '.join(unknown), ' '.join(by_name)))
for name in sys.argv[2:] or by_name:
    by_name[name]()
print('ok')
