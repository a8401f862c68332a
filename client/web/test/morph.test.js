// The viewer's geomorphs (src/morph.js): at alpha 0 every vertex of the new LOD is where its
// ancestor was shown, at 1 exactly at its own position, in between on the segment.
import test from 'node:test';
import assert from 'node:assert/strict';
import { VertexMorph } from '../src/morph.js';

const at = (a, v) => [a[3 * v], a[3 * v + 1], a[3 * v + 2]];

// Three vertices shown; a batch splits 0 into (0, 3), then 3 into (3, 4), and 1 into (1, 5).
function fixture() {
  const displayed = new Float32Array(18);
  displayed.set([0, 0, 0, 1, 0, 0, 0, 1, 0]);
  const target = new Float32Array(18);
  target.set([-0.5, 0, 0, 1.5, 0, 0, 0, 1, 0, 0.5, 0.5, 0, 0.25, -0.5, 1, 2, 2, 2]);
  const splits = new Uint32Array([0, 3, 3, 4, 1, 5]);
  return { displayed, target, splits };
}

test('alpha 0 shows every vertex at its ancestor, alpha 1 at its own position', () => {
  const { displayed, target, splits } = fixture();
  const morph = new VertexMorph(6);
  morph.begin(splits, displayed, target);
  morph.evaluate(0, displayed);
  assert.deepEqual(at(displayed, 3), [0, 0, 0], 'vt 3 starts at its parent 0');
  assert.deepEqual(at(displayed, 4), [0, 0, 0], 'vt 4 starts at its grandparent 0 (through 3)');
  assert.deepEqual(at(displayed, 5), [1, 0, 0], 'vt 5 starts at its parent 1');
  assert.deepEqual(at(displayed, 0), [0, 0, 0], 'vs 0 starts where it was shown');
  assert.deepEqual(at(displayed, 2), [0, 1, 0], 'an untouched vertex stays');
  assert.ok(morph.running);
  const written = morph.evaluate(1, displayed);
  assert.deepEqual([...written].sort(), [0, 1, 3, 4, 5]);
  assert.deepEqual(displayed, target, 'alpha 1 is the new LOD exactly');
  assert.ok(!morph.running, 'the morph is over at alpha 1');
});

test('intermediate positions lie on the segments from start to end', () => {
  const { displayed, target, splits } = fixture();
  const start = (() => {
    const d = displayed.slice();
    new VertexMorph(6).begin(splits, d, target);
    return d;
  })();
  const morph = new VertexMorph(6);
  morph.begin(splits, displayed, target);
  for (const alpha of [0.25, 0.5, 0.9]) {
    morph.evaluate(alpha, displayed);
    for (let v = 0; v < 6; ++v) {
      for (let k = 0; k < 3; ++k) {
        const s = start[3 * v + k], e = target[3 * v + k];
        const expected = v === 2 ? s : s + alpha * (e - s);
        assert.ok(Math.abs(displayed[3 * v + k] - expected) < 1e-6,
          `vertex ${v} axis ${k} at alpha ${alpha}: ${displayed[3 * v + k]} vs ${expected}`);
      }
    }
  }
});

test('a batch that arrives mid-morph continues from what is shown', () => {
  const { displayed, target, splits } = fixture();
  const morph = new VertexMorph(8);
  morph.begin(splits, displayed, target);
  morph.evaluate(0.5, displayed);
  const shown3 = at(displayed, 3);
  // The next batch splits 3 (still moving) into (3, 6).
  const target2 = new Float32Array(24);
  target2.set(target);
  target2.set([9, 9, 9], 18);
  const d2 = new Float32Array(24);
  d2.set(displayed);
  morph.begin(new Uint32Array([3, 6]), d2, target2);
  morph.evaluate(0, d2);
  assert.deepEqual(at(d2, 6), shown3, 'the new vertex starts where its parent is shown now');
  assert.deepEqual(at(d2, 3), shown3, 'no jump for a vertex already moving');
  morph.evaluate(1, d2);
  assert.deepEqual(d2, target2, 'both morphs land on the exact positions');
});

test('coarsening: every removed vertex glides to its ancestor, every vs to its coarse position', () => {
  // The fixture's batch applied: 6 vertices shown at their fine positions; back to 3.
  const { target: fine, splits } = fixture();
  const displayed = fine.slice();
  const coarse = new Float32Array(18);
  coarse.set([0, 0, 0, 1, 0, 0, 0, 1, 0]);
  const morph = new VertexMorph(6);
  morph.beginCoarsen(splits, displayed, coarse);
  morph.evaluate(0, displayed);
  assert.deepEqual(displayed, fine, 'alpha 0 is the finer LOD as shown');
  morph.evaluate(0.5, displayed);
  for (let v = 0; v < 6; ++v) {
    const ancestor = [0, 1, 2, 0, 0, 1][v];
    for (let k = 0; k < 3; ++k) {
      const expected = (fine[3 * v + k] + coarse[3 * ancestor + k]) / 2;
      assert.ok(Math.abs(displayed[3 * v + k] - expected) < 1e-6,
        `vertex ${v} axis ${k} at alpha 0.5: ${displayed[3 * v + k]} vs ${expected}`);
    }
  }
  const written = morph.evaluate(1, displayed);
  assert.deepEqual([...written].sort(), [0, 1, 3, 4, 5]);
  assert.deepEqual(at(displayed, 4), [0, 0, 0], 'vt 4 lands on its grandparent 0 (through 3)');
  assert.deepEqual(at(displayed, 5), [1, 0, 0], 'vt 5 lands on its parent 1');
  assert.deepEqual(displayed.subarray(0, 9), coarse.subarray(0, 9), 'the vertices that stay are the coarse LOD');
  assert.ok(!morph.running);
});

test('coarsening mid-morph goes on from what is shown', () => {
  const { displayed, target, splits } = fixture();
  const morph = new VertexMorph(6);
  morph.begin(splits, displayed, target);
  morph.evaluate(0.5, displayed);
  const shown = displayed.slice();
  const coarse = new Float32Array(18);
  coarse.set([0, 0, 0, 1, 0, 0, 0, 1, 0]);
  morph.beginCoarsen(splits, displayed, coarse);
  morph.evaluate(0, displayed);
  assert.deepEqual(displayed, shown, 'no jump when the direction changes');
  morph.evaluate(1, displayed);
  for (const [v, ancestor] of [[3, 0], [4, 0], [5, 1], [0, 0], [1, 1]]) {
    assert.deepEqual(at(displayed, v), at(coarse, ancestor), `vertex ${v} lands on ${ancestor}`);
  }
});
