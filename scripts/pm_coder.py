"""The range decoder, binarizations, models and coded vertex-split records (PROTOCOL.md 3.6).

Part of scripts/pm_reference.py (the entry point), written from proto/PROTOCOL.md alone.
"""

import math
import struct

from pm_format import ABSENT, FormatError, LocatedError, bitlen, div_trunc, rnd


# Range decoder and binarizations (3.6.1, 3.6.2)

class RangeDecoder:
    def __init__(self, data):
        self.data, self.pos, self.overrun = data, 5, False
        if len(data) < 5 or data[0] != 0:
            raise FormatError("range-coded payload must start with a 0 byte and hold 5 bytes")
        self.code = int.from_bytes(data[0:5], "big") & 0xFFFFFFFF
        if self.code == 0xFFFFFFFF:
            raise FormatError("range coder start code is 0xFFFFFFFF")
        self.range = 0xFFFFFFFF

    def _next_byte(self):
        if self.pos >= len(self.data):
            self.overrun = True
            return 0
        b = self.data[self.pos]
        self.pos += 1
        return b

    def _normalize(self):
        while self.range < (1 << 24):
            self.range = (self.range << 8) & 0xFFFFFFFF
            self.code = ((self.code << 8) | self._next_byte()) & 0xFFFFFFFF

    def bit(self, ctx, i):
        """A bit with context ctx[i] (a list of probabilities, updated in place)."""
        p = ctx[i]
        bound = (self.range >> 11) * p
        if self.code < bound:
            self.range = bound
            ctx[i] = p + ((2048 - p) >> 5)
            b = 0
        else:
            self.code -= bound
            self.range -= bound
            ctx[i] = p - (p >> 5)
            b = 1
        self._normalize()
        return b

    def direct(self):
        self.range >>= 1
        if self.code >= self.range:
            self.code -= self.range
            b = 1
        else:
            b = 0
        self._normalize()
        return b

    def finish(self):
        if self.overrun:
            raise FormatError("range decoder read past the end of the payload")
        if self.pos != len(self.data):
            raise FormatError("coded payload has %d unread bytes" % (len(self.data) - self.pos))


class UInt:
    def __init__(self):
        self.exp = [1024] * 40
        self.mant = [1024] * 40

    def read(self, rd):
        e = 0
        while e < 39 and rd.bit(self.exp, e):
            e += 1
        n = 1
        for i in range(e - 1, -1, -1):
            b = rd.bit(self.mant, e) if i == e - 1 else rd.direct()
            n = 2 * n + b
        return n - 1


class SInt:
    def __init__(self):
        self.ctx = [1024, 1024]  # zero, sign
        self.mag = UInt()

    def read(self, rd):
        if not rd.bit(self.ctx, 0):
            return 0
        negative = rd.bit(self.ctx, 1)
        value = self.mag.read(rd) + 1
        return -value if negative else value


class Index:
    def __init__(self):
        self.trees = {}

    def read(self, rd, size):
        if size > 32:
            t = None
        else:
            t = self.trees.setdefault(size, [1024] * 64)
        node, value = 1, 0
        for _ in range(bitlen(size - 1)):
            if t is not None:
                b = rd.bit(t, node)
                node = 2 * node + b
            else:
                b = rd.direct()
            value = 2 * value + b
        if value >= size:
            raise FormatError("index %d not below %d" % (value, size))
        return value


class Models:
    """The models of 3.6.3, kept for the whole stream."""

    def __init__(self):
        self.round_size, self.vs_first, self.vs_gap = UInt(), UInt(), UInt()
        self.wings = [1024, 1024]  # wings_both, wing_l
        self.vs_flag = [1024] * 16
        self.vl_index, self.vr_offset, self.placement = Index(), Index(), Index()
        self.wing_gap, self.wing_start = Index(), Index()  # encoding 4
        self.edge = [[SInt() for _ in range(3)] for _ in range(18)]
        self.offset = [[SInt() for _ in range(3)] for _ in range(18)]
        self.offset_rest = [[SInt() for _ in range(3)] for _ in range(18)]
        self.place_residual = [[SInt() for _ in range(3)] for _ in range(18)]
        self.error_delta, self.model_delta = SInt(), SInt()


# ---------------------------------------------------------------------------------------------
# Coded records (3.6.4 - 3.6.6)

def prediction(mesh, nb, il, ir, p):
    """P and sigma of 3.6.6 (il or ir is None for a missing wing)."""
    K = len(nb)
    if K > 4096:
        return [0, 0, 0], 0
    if il is not None and ir is not None:
        T = [nb[(il + t) % K] for t in range((ir - il) % K + 1)]
        A = [nb[(ir + t) % K] for t in range((il - ir) % K + 1)]
    else:
        T, A = [nb[il if il is not None else ir]], nb
    ST = [sum(mesh.pos[v][a] for v in T) for a in range(3)]
    SA = [sum(mesh.pos[v][a] for v in A) for a in range(3)]
    kT, kA = len(T), len(A)
    det = (kT + 1) * (kA + 1) - 1
    P = [div_trunc(kA * ST[a] - kT * SA[a], det) for a in range(3)]
    s = sum(abs(mesh.pos[v][a] - p[a]) for v in nb for a in range(3))
    return P, min(17, bitlen(s // (3 * K)))


def frame(mesh, nb, closed, p):
    """(N, z, t1, t2) of 3.6.6 for encoding 2; N is None without a frame."""
    K = len(nb)
    none = (None, 2, 0, 1)
    if K < 2 or K > 256:
        return none
    n = [0, 0, 0]
    terms = K if closed else K - 1
    for i in range(terms):
        x = [mesh.pos[nb[(i + 1) % K]][a] - p[a] for a in range(3)]
        y = [mesh.pos[nb[i]][a] - p[a] for a in range(3)]
        n[0] += x[1] * y[2] - x[2] * y[1]
        n[1] += x[2] * y[0] - x[0] * y[2]
        n[2] += x[0] * y[1] - x[1] * y[0]
    mags = [abs(c) for c in n]
    big = max(mags)
    if big == 0:
        return none
    z = mags.index(big)
    shift = max(0, bitlen(big) - 16)
    N = [c >> shift for c in n]
    t1, t2 = [a for a in range(3) if a != z]
    return N, z, t1, t2


def _plane_sums(S, a, b, c):
    """Adds face (a, b, c)'s n n^T, d n, n and d to S (3.6.6, binary64 in this order)."""
    e0, e1, e2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    f0, f1, f2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    n0 = e1 * f2 - e2 * f1
    n1 = e2 * f0 - e0 * f2
    n2 = e0 * f1 - e1 * f0
    d = n0 * a[0] + n1 * a[1] + n2 * a[2]
    S[0] += n0 * n0
    S[1] += n0 * n1
    S[2] += n0 * n2
    S[3] += n1 * n1
    S[4] += n1 * n2
    S[5] += n2 * n2
    S[6] += d * n0
    S[7] += d * n1
    S[8] += d * n2
    S[9] += n0
    S[10] += n1
    S[11] += n2
    S[12] += d


def _cofactors(m00, m01, m02, m11, m12, m22):
    c00 = m11 * m22 - m12 * m12
    c01 = m02 * m12 - m01 * m22
    c02 = m01 * m12 - m02 * m11
    c11 = m00 * m22 - m02 * m02
    c12 = m01 * m02 - m00 * m12
    c22 = m00 * m11 - m01 * m01
    det = m00 * c00 + m01 * c01 + m02 * c02
    return (c00, c01, c02, c11, c12, c22), det


def _solve(c, det, v):
    c00, c01, c02, c11, c12, c22 = c
    return [(c00 * v[0] + c01 * v[1] + c02 * v[2]) / det,
            (c01 * v[0] + c11 * v[1] + c12 * v[2]) / det,
            (c02 * v[0] + c12 * v[1] + c22 * v[2]) / det]


def predict_placement(mesh, nb, il, ir, p, D, limit):
    """The prediction of vs(after) of encodings 3, 4 and 6 (3.6.6), or None where it is not used."""
    K = len(nb)
    if K < 3 or K > 256:
        return None
    ring = [[float(mesh.pos[v][a] - p[a]) for a in range(3)] for v in nb]
    dd = [float(D[a]) for a in range(3)]
    y = [-dd[a] * 0.5 for a in range(3)]
    run = (ir - il) % K
    flatness = 0.0
    for _ in range(3):
        t = [y[a] + dd[a] for a in range(3)]
        S = [0.0] * 13
        for i in range(K):
            _plane_sums(S, t if (i - il) % K < run else y, ring[(i + 1) % K], ring[i])
        _plane_sums(S, y, t, ring[il])
        _plane_sums(S, t, y, ring[ir])
        trace = S[0] + S[3] + S[5]
        if not (trace > 0) or not math.isfinite(trace):
            return None
        r = trace * 1e-7
        _, det_plain = _cofactors(S[0], S[1], S[2], S[3], S[4], S[5])
        third = trace / 3
        flatness = det_plain / (third * third * third)
        c, det = _cofactors(S[0] + r, S[1], S[2], S[3] + r, S[4], S[5] + r)
        if not (det > 0) or not math.isfinite(det):
            return None
        rhs = [S[6] + r * (y[0] + dd[0] * 0.5), S[7] + r * (y[1] + dd[1] * 0.5),
               S[8] + r * (y[2] + dd[2] * 0.5)]
        x = _solve(c, det, rhs)
        g = [S[9], S[10], S[11]]
        ag = _solve(c, det, g)
        den = g[0] * ag[0] + g[1] * ag[1] + g[2] * ag[2]
        if den > 0:
            u = (g[0] * x[0] + g[1] * x[1] + g[2] * x[2] - S[12]) / den
            x = [x[a] - u * ag[a] for a in range(3)]
        y = [y[a] - x[a] for a in range(3)]
    if not (flatness > 1e-8):
        return None
    if not all(abs(v) < 2.0 ** 30 for v in y):
        return None
    Q = [p[a] + math.floor(y[a] + 0.5) for a in range(3)]
    return Q if all(0 <= q <= limit for q in Q) else None



class BatchState:
    """What the records of a coded batch carry from one record to the next."""

    def __init__(self, payload, encoding, prev_e_bits, prev_m_bits):
        header = 4 if encoding == 1 else 5  # encodings 2 to 6 add offset_shift
        if len(payload) < header + 5:
            raise FormatError("coded VSPL payload too short")
        self.encoding = encoding
        self.error_shift, self.model_shift = payload[0], payload[1]
        (self.edge_weight,) = struct.unpack_from("<h", payload, 2)
        self.offset_shift = payload[4] if encoding != 1 else 0
        if max(self.error_shift, self.model_shift, self.offset_shift) > 31:
            raise FormatError("coded VSPL shift over 31")
        self.rd = RangeDecoder(payload[header:])
        self.prev_e = prev_e_bits >> self.error_shift
        self.prev_m = prev_m_bits >> self.model_shift
        self.decoded = 0  # records decoded so far


def decode_vs(st, models, mesh, first, prev_vs, n0, marked):
    rd = st.rd
    if first:
        vs = models.vs_first.read(rd)
        if vs >= n0:
            raise FormatError("vs_first %d not below %d" % (vs, n0))
        return vs
    limit = min(n0 - 1, prev_vs + 1024)
    if st.encoding == 1:
        g = models.vs_gap.read(rd)
        v = prev_vs + 1
        while v <= limit:
            if v not in marked:
                if g == 0:
                    return v
                g -= 1
            v += 1
        raise FormatError("vs gap leads past the round's range")
    for v in range(prev_vs + 1, limit + 1):
        if v in marked:
            continue
        if rd.bit(models.vs_flag, min(len(mesh.vfaces[v]), 15)):
            return v
    raise FormatError("no vs flag set in the round's range")


def decode_wings(st, models, mesh, nb, closed, p):
    rd, K = st.rd, len(nb)
    if closed or rd.bit(models.wings, 0):
        has_l = has_r = True
    elif rd.bit(models.wings, 1):
        has_l, has_r = True, False
    else:
        has_l, has_r = False, True
    il = ir = None
    if closed and st.encoding in (4, 5, 6):  # canonical wings: vl before vr
        gap = models.wing_gap.read(rd, K - 1) + 1
        rank = models.wing_start.read(rd, K - gap)
        if K - gap <= 32:  # vl's rank among the starts, nearest pairs first
            def sq(v):
                return sum((c - d) ** 2 for c, d in zip(mesh.pos[v], p))
            rank = sorted(range(K - gap), key=lambda a: (sq(nb[a]) + sq(nb[a + gap]), a))[rank]
        return rank, rank + gap
    if has_l:
        il = models.vl_index.read(rd, K)
        if has_r:
            ir = (il + 1 + models.vr_offset.read(rd, K - 1)) % K
    else:
        ir = models.vr_offset.read(rd, K)
    return il, ir


def decode_edge(st, models, mesh, nb, closed, P, sigma, p, limit):
    rd = st.rd
    if st.encoding == 1:
        R = [models.edge[sigma][a].read(rd) for a in range(3)]
    else:
        N, z, t1, t2 = frame(mesh, nb, closed, p)
        u = models.edge[sigma][0].read(rd)
        v = models.edge[sigma][1].read(rd)
        w = models.edge[sigma][2].read(rd)
        C = 0 if N is None else rnd(-(N[t1] * u + N[t2] * v), N[z])
        R = [0, 0, 0]
        R[t1], R[t2], R[z] = u, v, w + C
    D = [R[a] + ((st.edge_weight * P[a] + 128) >> 8) for a in range(3)]
    if not all(-limit <= d <= limit for d in D):
        raise FormatError("edge vector %r out of range" % D)
    return D


def decode_positions(st, models, D, sigma, p, limit, guess=None, frm=None):
    rd = st.rd
    if guess is not None:  # encoding 3 with a prediction: vs(after) as its residual, in the frame
        L = abs(D[0]) + abs(D[1]) + abs(D[2])
        sigma_o = min(17, bitlen(L // 3))
        N, z, t1, t2 = frm
        u, v, w = (models.place_residual[sigma_o][a].read(rd) for a in range(3))
        if max(abs(u), abs(v)) > limit:
            raise FormatError("placement residual out of range")
        res = [0, 0, 0]
        res[t1], res[t2] = u, v
        res[z] = w + (0 if N is None else rnd(-(N[t1] * u + N[t2] * v), N[z]))
        vs_pos, vt_pos = [0, 0, 0], [0, 0, 0]
        for a in range(3):
            if not -limit <= res[a] <= limit:
                raise FormatError("placement residual out of range")
            vs_pos[a] = guess[a] + res[a]
            vt_pos[a] = vs_pos[a] + D[a]
            if not (0 <= vs_pos[a] <= limit and 0 <= vt_pos[a] <= limit):
                raise FormatError("decoded position off the grid")
        return vs_pos, vt_pos
    j = models.placement.read(rd, 17)
    if st.encoding == 1:
        sigma_o, step = sigma, 1
    else:
        L = abs(D[0]) + abs(D[1]) + abs(D[2])
        sigma_o = min(17, bitlen(L // 3))
        step = 1 if st.offset_shift == 0 else max(1, L >> st.offset_shift)
    rho = min(17, bitlen(step))
    vs_pos, vt_pos = [0, 0, 0], [0, 0, 0]
    for a in range(3):
        o = models.offset[sigma_o][a].read(rd)
        if step > 1:
            if not -limit <= o <= limit:
                raise FormatError("placement offset out of range")
            o = o * step + models.offset_rest[rho][a].read(rd)
        q = p[a] - o
        vs_pos[a] = (16 * q - j * D[a] + 7) >> 4
        vt_pos[a] = vs_pos[a] + D[a]
        if not (0 <= vs_pos[a] <= limit and 0 <= vt_pos[a] <= limit):
            raise FormatError("decoded position off the grid")
    return vs_pos, vt_pos


def decode_errors(st, models):
    rd = st.rd
    e = st.prev_e - models.error_delta.read(rd)
    m = st.prev_m - models.model_delta.read(rd)
    if not 0 <= e < (1 << (32 - st.error_shift)) or not 0 <= m < (1 << (32 - st.model_shift)):
        raise FormatError("decoded error out of range")
    st.prev_e, st.prev_m = e, m
    return e << st.error_shift, m << st.model_shift


def decode_coded_batch(payload, encoding, count, mesh, models, prev_bits, head, on_record):
    """Decodes and applies `count` coded records; on_record(record) checks each one."""
    st = BatchState(payload, encoding, *prev_bits)
    limit = (1 << head["bits"]) - 1
    try:
        _decode_rounds(st, count, mesh, models, limit, on_record)
        st.rd.finish()
    except LocatedError:
        raise
    except FormatError as e:
        raise FormatError("coded record %d, near byte %d of the coded bytes: %s"
                          % (st.decoded, st.rd.pos, e))


def _decode_rounds(st, count, mesh, models, limit, on_record):
    """The rounds of 3.6.5 until `count` records are decoded."""
    # Encoding 6 codes a round's records in groups of 4: the fronts, then the rest of each.
    group_size = 4 if st.encoding == 6 else 1
    done = 0
    while done < count:
        k = models.round_size.read(st.rd) + 1
        if k > count - done:
            raise FormatError("round of %d splits, only %d left in the batch" % (k, count - done))
        n0 = len(mesh.pos)
        marked = set()
        prev_vs = None
        for g0 in range(0, k, group_size):
            fronts = []
            for r in range(g0, min(k, g0 + group_size)):
                vs = decode_vs(st, models, mesh, r == 0, prev_vs, n0, marked)
                nb, closed = mesh.canonical_fan(vs)
                if len(nb) < 2:
                    raise FormatError("vertex %d has fewer than 2 neighbours" % vs)
                p = mesh.pos[vs]
                il, ir = decode_wings(st, models, mesh, nb, closed, p)
                P, sigma = prediction(mesh, nb, il, ir, p)
                D = decode_edge(st, models, mesh, nb, closed, P, sigma, p, limit)
                fronts.append((vs, nb, closed, p, il, ir, D, sigma))
                marked.add(vs)
                marked.update(nb)
                prev_vs = vs
            records = []
            for vs, nb, closed, p, il, ir, D, sigma in fronts:
                guess = frm = None
                if st.encoding in (3, 4, 6) and closed:
                    guess = predict_placement(mesh, nb, il, ir, p, D, limit)
                    frm = frame(mesh, nb, closed, p)
                vs_pos, vt_pos = decode_positions(st, models, D, sigma, p, limit, guess, frm)
                e_bits, m_bits = decode_errors(st, models)
                vl = nb[il] if il is not None else ABSENT
                vr = nb[ir] if ir is not None else ABSENT
                records.append((vs, vl, vr, vs_pos, vt_pos, e_bits, m_bits))
                st.decoded += 1
            # The group's splits touch disjoint fans: applied after it, as after each record.
            for rec in records:
                on_record(rec)
        done += k


def parse_raw_records(data, count):
    if len(data) != 44 * count:
        raise FormatError("raw VSPL records are %d bytes, expected %d" % (len(data), 44 * count))
    records = []
    for k in range(count):
        vs, vl, vr, *c = struct.unpack_from("<3I6i", data, 44 * k)
        e_bits, m_bits = struct.unpack_from("<II", data, 44 * k + 36)
        records.append((vs, vl, vr, c[0:3], c[3:6], e_bits, m_bits))
    return records
