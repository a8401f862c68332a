// Geomorphs (Hoppe 1996) for a viewer that refines as batches arrive: instead of popping to the
// next LOD, every vertex a batch creates starts where its ancestor is shown and glides to its
// own position, and every split vertex vs glides from where it is shown to where it goes.
//
// Works on the displayed positions (the GPU buffer's contents, model units, 3 floats a vertex)
// and touches only the vertices of the batches in flight, so a frame costs what the batch
// changed, not the size of the mesh.

export class VertexMorph {
  constructor(capacityVertices) {
    this.start = new Float32Array(3 * capacityVertices);
    this.end = new Float32Array(3 * capacityVertices);
    this.active = new Uint32Array(capacityVertices);  // vertices in flight
    this.isActive = new Uint8Array(capacityVertices);
    this.count = 0;
  }

  get running() {
    return this.count > 0;
  }

  // Starts moving to a refined mesh. `splits` holds the batch's (vs, vt) pairs in the order
  // they were applied; `target` the exact model positions after the batch; `displayed` what
  // is shown now, possibly mid-way through an earlier morph, which then continues from there.
  begin(splits, displayed, target) {
    for (let s = 0; s < splits.length; s += 2) {
      const vs = splits[s], vt = splits[s + 1];
      // vt is born at its parent's shown position: vs's as it is shown before this split
      // (vs itself may have been created by an earlier split of the batch).
      displayed[3 * vt] = displayed[3 * vs];
      displayed[3 * vt + 1] = displayed[3 * vs + 1];
      displayed[3 * vt + 2] = displayed[3 * vs + 2];
      this.#activate(vs);
      this.#activate(vt);
    }
    for (let i = 0; i < this.count; ++i) {
      const v3 = 3 * this.active[i];
      for (let k = 0; k < 3; ++k) {
        this.start[v3 + k] = displayed[v3 + k];
        this.end[v3 + k] = target[v3 + k];
      }
    }
  }

  // Starts moving to a coarser mesh (Hoppe's geomorph, the other way): the finer faces stay
  // shown, and every vertex the coarsening removes glides to its ancestor, every vs to its
  // coarser position; at alpha 1 the coarser faces can replace the finer ones without a pop.
  // `splits` holds the undone splits' (vs, vt) pairs in the order they were first applied;
  // `target` the exact coarse positions of the vertices that stay.
  beginCoarsen(splits, displayed, target) {
    const end = this.end;
    const coarseVertices = splits.length > 0 ? splits[1] : 0;  // the first vt removed
    for (let s = 0; s < splits.length; s += 2) {
      const vs = splits[s], vt = splits[s + 1];
      // vs is older than vt: a vertex that stays (to its coarse position), or one removed
      // whose ancestor's position was set by its own pair, earlier in this loop.
      if (vs < coarseVertices) {
        this.#activate(vs);
        end.set(target.subarray(3 * vs, 3 * vs + 3), 3 * vs);
      }
      this.#activate(vt);
      end.copyWithin(3 * vt, 3 * vs, 3 * vs + 3);
    }
    // Every vertex in flight, from an earlier morph too, goes on from where it is shown.
    for (let i = 0; i < this.count; ++i) {
      const v3 = 3 * this.active[i];
      this.start.set(displayed.subarray(v3, v3 + 3), v3);
    }
  }

  // Writes the positions at `alpha` in [0, 1] into `displayed`: start + alpha (end - start)
  // on the segment; at 1 exactly `end`, and the morph is over. Returns the vertices written
  // (to upload), as a subarray valid until the next call.
  evaluate(alpha, displayed) {
    const a = Math.min(Math.max(alpha, 0), 1);
    const written = this.active.subarray(0, this.count);
    for (let i = 0; i < this.count; ++i) {
      const v3 = 3 * this.active[i];
      for (let k = 0; k < 3; ++k) {
        const s = this.start[v3 + k], e = this.end[v3 + k];
        displayed[v3 + k] = a >= 1 ? e : s + a * (e - s);
      }
    }
    if (a >= 1) {
      for (let i = 0; i < this.count; ++i) this.isActive[this.active[i]] = 0;
      const done = this.count;
      this.count = 0;
      return this.active.subarray(0, done);
    }
    return written;
  }

  #activate(v) {
    if (this.isActive[v]) return;
    this.isActive[v] = 1;
    this.active[this.count++] = v;
  }
}
