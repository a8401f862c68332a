"""The mesh, its vertex splits, canonical fan and finest-LOD checksum (PROTOCOL.md 1, 3.5).

Part of scripts/pm_reference.py (the entry point), written from proto/PROTOCOL.md alone.
"""

import struct

from pm_format import ABSENT, FormatError, crc32c


# The mesh and vertex splits (1)

class Mesh:
    """Positions (grid units) and faces in PM order, with the faces around every vertex."""

    def __init__(self, positions, faces):
        self.pos = [list(p) for p in positions]
        self.faces = [list(f) for f in faces]
        self.vfaces = [set() for _ in self.pos]
        for fi, f in enumerate(self.faces):
            for v in f:
                self.vfaces[v].add(fi)

    def check_manifold(self):
        """The base mesh must be an oriented manifold (3.2, checked by the client): no
        repeated corner, every directed edge in at most one face, one fan per vertex."""
        edges = set()
        for f in self.faces:
            if len(set(f)) != 3:
                raise FormatError("base face %r repeats a vertex" % f)
            for k in range(3):
                edge = (f[k], f[(k + 1) % 3])
                if edge in edges:
                    raise FormatError("base edge %r is in two faces the same way" % (edge,))
                edges.add(edge)
        for v in range(len(self.pos)):
            self.fan(v)

    def fan(self, v):
        """Faces around v in fan order as (face, a, b), and whether the fan is closed."""
        corners = {}
        for fi in self.vfaces[v]:
            f = self.faces[fi]
            k = f.index(v)
            corners[fi] = (f[(k + 1) % 3], f[(k + 2) % 3])
        by_b = {}
        a_set = set()
        for fi, (a, b) in corners.items():
            by_b[b] = fi
            a_set.add(a)
        if not corners:
            return [], False
        starts = [fi for fi, (a, b) in corners.items() if b not in a_set]
        closed = not starts
        if len(starts) > 1:
            raise FormatError("vertex %d is not manifold (fan in pieces)" % v)
        start = min(corners) if closed else starts[0]
        order, fi = [], start
        while True:
            a, b = corners[fi]
            order.append((fi, a, b))
            nxt = by_b.get(a)
            if nxt is None or nxt == start:
                break
            fi = nxt
            if len(order) > len(corners):
                raise FormatError("vertex %d has an inconsistent fan" % v)
        if len(order) != len(corners):
            raise FormatError("vertex %d is not manifold (fan in pieces)" % v)
        return order, closed

    def canonical_fan(self, v):
        """nb of 3.6.4 and whether the fan is closed."""
        order, closed = self.fan(v)
        nb = [b for _, _, b in order]
        if not closed and order:
            nb.append(order[-1][1])
        if closed and nb:
            k = nb.index(min(nb))
            nb = nb[k:] + nb[:k]
        return nb, closed

    def split(self, vs, vl, vr, vs_pos, vt_pos):
        """Applies one vertex split (section 1); raises FormatError if it is invalid."""
        n = len(self.pos)
        if vs >= n or (vl != ABSENT and vl >= n) or (vr != ABSENT and vr >= n):
            raise FormatError("split references a vertex that does not exist")
        if vl == ABSENT and vr == ABSENT:
            raise FormatError("split has no wing")
        if vs in (vl, vr) or (vl != ABSENT and vl == vr):
            raise FormatError("split repeats a vertex")
        order, closed = self.fan(vs)
        neighbours = {a for _, a, _ in order} | {b for _, _, b in order}
        for w in (vl, vr):
            if w != ABSENT and w not in neighbours:
                raise FormatError("wing %d is not a neighbour of %d" % (w, vs))
        first = next((i for i, (_, _, b) in enumerate(order) if vl != ABSENT and b == vl), None)
        last = next((i for i, (_, a, _) in enumerate(order) if vr != ABSENT and a == vr), None)
        if closed and (first is None or last is None):
            raise FormatError("split of %d: a wing or a run end is missing on a closed fan" % vs)
        moved = []
        if first is not None or last is not None:
            i = 0 if first is None else first
            j = len(order) - 1 if last is None else last
            while True:
                moved.append(order[i])
                if i == j:
                    break
                i = (i + 1) % len(order)
        for _, a, b in moved:
            if (vl != ABSENT and a == vl) or (vr != ABSENT and b == vr):
                raise FormatError("split of %d would move a face that stays with it" % vs)
        vt = n
        self.pos[vs] = list(vs_pos)
        self.pos.append(list(vt_pos))
        self.vfaces.append(set())
        for fi, _, _ in moved:
            f = self.faces[fi]
            f[f.index(vs)] = vt
            self.vfaces[vs].discard(fi)
            self.vfaces[vt].add(fi)
        if vl != ABSENT:
            self._add_face([vs, vt, vl])
        if vr != ABSENT:
            self._add_face([vt, vs, vr])

    def _add_face(self, f):
        fi = len(self.faces)
        self.faces.append(f)
        for v in f:
            self.vfaces[v].add(fi)

    def checksum(self):
        """finest_checksum of 3.5."""
        crc = 0
        flat = [c for p in self.pos for c in p]
        crc = crc32c(struct.pack("<%di" % len(flat), *flat), crc)
        idx = [i for f in self.faces for i in f]
        return crc32c(struct.pack("<%dI" % len(idx), *idx), crc)
