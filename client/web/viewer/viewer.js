// pmstream's browser viewer: streams a progressive mesh from pmstream-server and shows it as
// it sharpens. The base mesh shows as soon as its frame arrives; every batch of vertex splits
// refines the same GPU buffers in place (LOD n is a prefix of the vertex and face arrays, so
// a batch uploads its new vertices, the vertices it moved and the face prefix), and geomorphs
// blend each refinement in over a few frames instead of popping.
//
// Page parameters (all optional): server=ws://HOST:PORT, model=ID, token=T, rate=BYTES_PER_S,
// faces=N (stop after the batch that reaches N faces), morph=MS (0: no geomorph), auto=1
// (stream at once), report=URL (POST a JSON summary there when the stream ends: for tests),
// pictures=K1,K2,... (with auto=1: add PNG pictures of the LODs after K1, K2, ... batches),
// stopafter=K (press Stop once K batches have arrived), slice=MS (the longest the decoder runs
// before the page draws, default 8; 0: each frame in one go).

import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { PmDecoder } from '../src/pmstream.js';
import { streamModel } from '../src/stream_client.js';
import { VertexMorph } from '../src/morph.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const fmt = (n) => Math.round(n).toLocaleString('en-US');

// Draco's decoder, loaded once (WebAssembly, about 300 KB).
const DRACO_DIR = '../node_modules/three/examples/jsm/libs/draco/';
let dracoModule = null;
function loadDraco() {
  dracoModule ??= fetch(DRACO_DIR + 'draco_decoder.wasm')
    .then((r) => {
      if (!r.ok) throw new Error(`cannot load ${DRACO_DIR}draco_decoder.wasm: ${r.status}`);
      return r.arrayBuffer();
    })
    // eslint-disable-next-line no-undef
    .then((wasmBinary) => DracoDecoderModule({ wasmBinary }));
  return dracoModule;
}

// The server's HTTP address for the model list (same host and port as the WebSocket).
function httpBase(server) {
  return server.replace(/^ws(s?):\/\//, 'http$1://').replace(/\/+$/, '');
}

// A canvas at half the size (pictures for the documentation).
function halfSize(canvas) {
  const half = document.createElement('canvas');
  half.width = Math.round(canvas.width / 2);
  half.height = Math.round(canvas.height / 2);
  half.getContext('2d').drawImage(canvas, 0, 0, half.width, half.height);
  return half;
}

// --- the 3D view ------------------------------------------------------------------------------

class MeshView {
  constructor(canvas) {
    try {
      this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true });
    } catch (error) {
      // No WebGL (a headless machine without a GPU): the page still streams and decodes.
      this.renderer = null;
      this.webglError = String(error.message || error);
      return;
    }
    this.renderer.setPixelRatio(window.devicePixelRatio);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x20242a);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.001, 1000);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 1.6));
    this.light = new THREE.DirectionalLight(0xffffff, 1.8);
    this.camera.add(this.light);
    this.light.position.set(0.5, 1, 1);
    this.scene.add(this.camera);
    this.controls = new OrbitControls(this.camera, canvas);
    // Flat shading takes each face's normal from the fragment's screen derivatives, so no
    // normals are uploaded or recomputed while the mesh refines.
    this.material = new THREE.MeshStandardMaterial({
      color: 0xd8c8a8, flatShading: true, roughness: 0.75, metalness: 0.0,
      polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1,
    });
    this.wireMaterial = new THREE.MeshBasicMaterial({ color: 0x202020, wireframe: true });
    this.mesh = null;
    this.frames = 0;
    const resize = () => {
      const w = canvas.clientWidth, h = canvas.clientHeight;
      this.renderer.setSize(w, h, false);
      this.camera.aspect = w / Math.max(h, 1);
      this.camera.updateProjectionMatrix();
    };
    window.addEventListener('resize', resize);
    resize();
  }

  get ok() {
    return this.renderer !== null;
  }

  // New buffers for a stream: sized once for the finest LOD, filled as batches arrive.
  reset(positions, faces) {
    if (!this.ok) return;
    if (this.mesh) {
      this.scene.remove(this.mesh, this.wire);
      this.mesh.geometry.dispose();
    }
    const geometry = new THREE.BufferGeometry();
    this.position = new THREE.BufferAttribute(positions, 3).setUsage(THREE.DynamicDrawUsage);
    this.index = new THREE.BufferAttribute(faces, 1).setUsage(THREE.DynamicDrawUsage);
    geometry.setAttribute('position', this.position);
    geometry.setIndex(this.index);
    geometry.setDrawRange(0, 0);
    // The buffers hold unused room; bounds come from the base mesh (fit), not from it.
    geometry.boundingSphere = new THREE.Sphere(new THREE.Vector3(), Infinity);
    this.mesh = new THREE.Mesh(geometry, this.material);
    this.wire = new THREE.Mesh(geometry, this.wireMaterial);
    this.wire.visible = $('wire').checked;
    this.scene.add(this.mesh, this.wire);
  }

  // Frames the camera on the first `count` vertices.
  fit(positions, count) {
    if (!this.ok || count === 0) return;
    const box = new THREE.Box3();
    const p = new THREE.Vector3();
    for (let v = 0; v < count; ++v) box.expandByPoint(p.fromArray(positions, 3 * v));
    const center = box.getCenter(new THREE.Vector3());
    const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 1e-9);
    this.controls.target.copy(center);
    this.camera.near = radius / 100;
    this.camera.far = radius * 100;
    this.camera.position.copy(center).add(new THREE.Vector3(0.4, 0.3, 1).normalize()
      .multiplyScalar(radius * 2.6));
    this.camera.updateProjectionMatrix();
    this.controls.update();
  }

  // Marks what changed for the next upload: the faces drawn, the face ranges given as
  // (start, end) pairs of indices into the face array, and a range of vertices.
  changed(faceCount, faceRanges, firstVertex, endVertex) {
    if (!this.ok) return;
    this.mesh.geometry.setDrawRange(0, 3 * faceCount);
    for (let i = 0; i < faceRanges.length; i += 2) {
      if (faceRanges[i + 1] > faceRanges[i]) {
        this.index.addUpdateRange(faceRanges[i], faceRanges[i + 1] - faceRanges[i]);
        this.index.needsUpdate = true;
      }
    }
    this.touchVertices(firstVertex, endVertex);
  }

  // Vertices [first, end) changed (three.js merges adjacent ranges before uploading).
  touchVertices(first, end) {
    if (!this.ok || end <= first) return;
    this.position.addUpdateRange(3 * first, 3 * (end - first));
    this.position.needsUpdate = true;
  }

  // Renders now and returns the share of the canvas's pixels the mesh covers (not the
  // background), and the picture as a PNG data URL if asked: what a test can check of the view.
  snapshot(withPicture) {
    if (!this.ok) return null;
    this.render();
    // Read in the same task as the render: the drawing buffer is still there.
    const canvas = this.renderer.domElement;
    const copy = document.createElement('canvas');
    copy.width = canvas.width;
    copy.height = canvas.height;
    const ctx = copy.getContext('2d');
    ctx.drawImage(canvas, 0, 0);
    const { data } = ctx.getImageData(0, 0, copy.width, copy.height);
    // The corner is background (the camera frames the mesh in the middle).
    const [r, g, b] = [data[0], data[1], data[2]];
    let covered = 0;
    for (let i = 0; i < data.length; i += 4) {
      if (Math.abs(data[i] - r) + Math.abs(data[i + 1] - g) + Math.abs(data[i + 2] - b) > 12) covered += 1;
    }
    return {
      width: copy.width, height: copy.height, covered: covered / (data.length / 4),
      picture: withPicture ? halfSize(copy).toDataURL('image/png') : undefined,
    };
  }

  setWireframe(on) {
    if (this.wire) this.wire.visible = on;
  }

  render() {
    if (!this.ok) return;
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
    this.frames += 1;
  }
}

// --- one stream -------------------------------------------------------------------------------

const view = new MeshView($('view'));
let session = null;  // the stream being shown

class Session {
  constructor(options) {
    this.options = options;
    this.started = performance.now();
    this.batchFaces = [];       // faces after each batch boundary (0: the base mesh)
    this.bytes = 0;
    this.batches = 0;
    this.error = 0;
    this.baseMs = null;
    this.morphs = 0;
    this.morphMs = options.morphMs;
    this.morph = null;
    this.morphStart = 0;
    this.abort = new AbortController();
    this.longestDrawMs = 0;  // while streaming: the longest frame's work (upload and draw)
  }

  async run() {
    const draco = await loadDraco();
    // With its split history, the LOD slider moves the decoder's mesh to any batch received.
    this.decoder = new PmDecoder(draco, { history: true });
    const result = await streamModel({
      server: this.options.server, model: this.options.model, token: this.options.token,
      rate: this.options.rate || undefined, maxFaces: this.options.maxFaces || undefined,
      decoder: this.decoder, sliceMs: this.options.sliceMs,
      onMessage: (m) => { if (m.type === 'hello') this.hello = m; },
      onBytes: (n) => { this.bytes = n; },
      onEvent: (e) => this.onEvent(e),
      signal: this.abort.signal,
    });
    this.end = result.end;
    this.connections = result.connections;
    this.decodeTurns = result.yields;
    this.longestSliceMs = result.longestSliceMs;
    this.seconds = (performance.now() - this.started) / 1000;
    return result;
  }

  onEvent(event) {
    const mesh = this.decoder.mesh;
    if (event.type === 'head') {
      const { positions } = mesh;
      // What is displayed (model units), and the exact target positions for the geomorphs.
      this.displayed = new Float32Array(positions.length);
      this.target = new Float32Array(positions.length);
      this.morph = new VertexMorph(positions.length / 3);
      // The GPU's copy of the faces: the LOD slider rewrites it, never the decoder's.
      this.faces = new Uint32Array(mesh.faces.length);
      this.shownFaces = 0;      // faces in this.faces (what the GPU has)
      this.facesDirty = false;  // the decoder's faces changed since
      this.facesAfterMorph = false;  // the LOD slider coarsened: faces change once it lands
      this.uploadedFaceInts = 0;
      this.drawnFaceInts = 0;   // what uploading every face drawn at each sync would have sent
      view.reset(this.displayed, this.faces);
    } else if (event.type === 'base') {
      this.decoder.gridToModel(this.target, 0, mesh.vertexCount);
      this.displayed.set(this.target.subarray(0, 3 * mesh.vertexCount));
      view.fit(this.displayed, mesh.vertexCount);
      view.touchVertices(0, mesh.vertexCount);
      this.facesDirty = true;
      this.baseMs = performance.now() - this.started;
      this.batchFaces.push(event.faces);
    } else if (event.type === 'batch') {
      this.batches += 1;
      this.error = event.error;
      // Events come once the whole frame is applied: the batch's own counts are the event's.
      this.batchFaces.push(event.faces);
      this.refine(event);
      // The Stop button, pressed by the page itself after stopafter=K batches (for tests).
      if (this.options.stopAfter && this.batches >= this.options.stopAfter) this.abort.abort();
    } else if (event.type === 'done') {
      this.checksumOk = event.checksumOk;
    }
  }

  // A batch arrived: the new exact positions of every vertex it split or created, then either
  // a geomorph towards them or the new positions at once.
  refine(event) {
    const { splits } = event;
    const mesh = this.decoder.mesh;
    for (let s = 0; s < splits.length; ++s) {
      this.decoder.gridToModel(this.target, splits[s], splits[s] + 1);
    }
    const firstNew = event.vertices - splits.length / 2;
    if (this.morphMs > 0) {
      this.morph.begin(splits, this.displayed, this.target);
      this.morphStart = performance.now();
      this.morphs += 1;
    } else {
      for (let s = 0; s < splits.length; ++s) {
        const v3 = 3 * splits[s];
        this.displayed[v3] = this.target[v3];
        this.displayed[v3 + 1] = this.target[v3 + 1];
        this.displayed[v3 + 2] = this.target[v3 + 2];
      }
    }
    // New vertices are one range at the end; the split vertices vs are anywhere below them.
    view.touchVertices(firstNew, event.vertices);
    for (let s = 0; s < splits.length; s += 2) view.touchVertices(splits[s], splits[s] + 1);
    this.facesDirty = true;
  }

  // Once a frame, before drawing: brings the GPU's faces up to the decoder's. A batch appends
  // faces and rewrites corners of faces around each vs in place; those are found by comparing
  // the face prefix the GPU has (a linear pass, far cheaper than uploading all of it), then
  // uploaded as ranges (runs closer than MERGE_GAP indices are sent as one).
  syncFaces() {
    if (!this.facesDirty) return;
    this.facesDirty = false;
    const MERGE_GAP = 48;
    const src = this.decoder.mesh.faces, dst = this.faces;
    const oldEnd = 3 * this.shownFaces, newEnd = 3 * this.decoder.mesh.faceCount;
    const ranges = [];
    let start = -1, last = -1;
    // (The LOD slider may have coarsened: then only the shorter prefix is compared.)
    for (let i = 0, end = Math.min(oldEnd, newEnd); i < end; ++i) {
      if (src[i] === dst[i]) continue;
      dst[i] = src[i];
      if (start >= 0 && i - last <= MERGE_GAP) {
        last = i;
      } else {
        if (start >= 0) ranges.push(start, last + 1);
        start = last = i;
      }
    }
    if (start >= 0) ranges.push(start, last + 1);
    if (newEnd > oldEnd) {
      dst.set(src.subarray(oldEnd, newEnd), oldEnd);
      ranges.push(oldEnd, newEnd);
    }
    for (let i = 0; i < ranges.length; i += 2) this.uploadedFaceInts += ranges[i + 1] - ranges[i];
    this.drawnFaceInts += newEnd;
    this.shownFaces = this.decoder.mesh.faceCount;
    view.changed(this.shownFaces, ranges, 0, 0);
  }

  // Called every animation frame: advances a running geomorph.
  animate(now) {
    this.syncFaces();
    if (!this.morph || !this.morph.running) return;
    this.#evaluateMorph((now - this.morphStart) / this.morphMs);
  }

  // Lands a running geomorph at once (before the LOD slider starts another).
  finishMorph() {
    if (this.morph && this.morph.running) this.#evaluateMorph(1);
  }

  #evaluateMorph(alpha) {
    const written = this.morph.evaluate(alpha, this.displayed);
    for (let i = 0; i < written.length; ++i) view.touchVertices(written[i], written[i] + 1);
    if (!this.morph.running && this.facesAfterMorph) {
      // A coarsening geomorph has landed: its vertices sit on their ancestors, and the
      // coarser faces replace the finer ones in the same frame.
      this.facesAfterMorph = false;
      this.facesDirty = true;
      this.syncFaces();
    }
  }

  // Resolves once what is shown has caught up with the decoder (no geomorph running, faces
  // uploaded): for tests and pictures.
  async settled(timeoutMs = 10000) {
    const deadline = performance.now() + (this.morphMs || 0) + timeoutMs;
    while ((this.morph.running || this.facesDirty || this.facesAfterMorph) && performance.now() < deadline) {
      await new Promise((resolve) => setTimeout(resolve, 20));
    }
  }

  // Whether the buffers shown are exactly the decoder's mesh: the face count drawn, the faces,
  // and the positions, against a fresh conversion of all of them (not the morph's targets).
  shownMatchesDecoder() {
    const { vertexCount, faceCount, faces } = this.decoder.mesh;
    if (this.shownFaces !== faceCount) return false;
    const exact = new Float32Array(3 * vertexCount);
    this.decoder.gridToModel(exact, 0, vertexCount);
    for (let i = 0; i < 3 * vertexCount; ++i) if (this.displayed[i] !== exact[i]) return false;
    for (let i = 0; i < 3 * faceCount; ++i) if (this.faces[i] !== faces[i]) return false;
    return true;
  }

  // Shows the LOD after `k` batches of what was received: the decoder undoes or redoes the
  // splits in between (its history), and the move is a geomorph like a batch's. Refining,
  // the new vertices start on their ancestors and the finer faces show at once; coarsening,
  // the finer faces stay while the vertices glide to their ancestors, then the coarser faces
  // replace them. Only the vertices the splits touched and the face corners that differ are
  // uploaded.
  showLod(k) {
    const decoder = this.decoder;
    this.finishMorph();
    const before = decoder.mesh.vertexCount;
    const t0 = performance.now();
    const { splits } = decoder.goToLod(k);
    const moveMs = performance.now() - t0;
    const { mesh } = decoder;
    const coarsen = mesh.vertexCount < before;
    // The exact positions after the move: of every vs, and refining, of every vt (coarsening,
    // the vertices removed are going to their ancestors instead).
    for (let s = 0; s < splits.length; s += coarsen ? 2 : 1) {
      decoder.gridToModel(this.target, splits[s], splits[s] + 1);
    }
    if (this.morphMs > 0 && splits.length > 0) {
      if (coarsen) {
        this.morph.beginCoarsen(splits, this.displayed, this.target);
        this.facesAfterMorph = true;
      } else {
        this.morph.begin(splits, this.displayed, this.target);
        this.facesDirty = true;
      }
      this.morphStart = performance.now();
      this.morphs += 1;
    } else {
      for (let s = 0; s < splits.length; s += coarsen ? 2 : 1) {
        const v3 = 3 * splits[s];
        this.displayed.set(this.target.subarray(v3, v3 + 3), v3);
        view.touchVertices(splits[s], splits[s] + 1);
      }
      this.facesDirty = true;
    }
    return { batches: k, faces: mesh.faceCount, vertices: mesh.vertexCount, moveMs, splits: splits.length / 2 };
  }
}

// --- the panel --------------------------------------------------------------------------------

function statsText(s) {
  const lines = [];
  const total = s.hello ? s.hello.bytes : 0;
  const secs = (performance.now() - s.started) / 1000;
  lines.push(`bytes     ${fmt(s.bytes)}${total ? ` / ${fmt(total)} (${Math.round(100 * s.bytes / total)} %)` : ''}`);
  lines.push(`rate      ${fmt(s.bytes / Math.max(secs, 1e-3) / 1000)} kB/s` +
    (s.hello && s.hello.rate ? ` (cap ${fmt(s.hello.rate / 1000)} kB/s)` : ''));
  if (s.decoder && s.decoder.head) {
    const m = s.decoder.mesh;
    lines.push(`batches   ${s.batches}${s.hello ? ' / ' + s.hello.batches : ''}`);
    lines.push(`faces     ${fmt(m.faceCount)}   vertices ${fmt(m.vertexCount)}`);
    lines.push(`error     ${s.batches ? s.error.toPrecision(3) : 'base mesh'}`);
  }
  if (s.baseMs !== null) lines.push(`base mesh after ${fmt(s.baseMs)} ms`);
  if (s.end) {
    lines.push(`ended     ${s.end.reason} after ${s.seconds.toFixed(2)} s` +
      (s.connections > 1 ? `, ${s.connections - 1} resumes` : ''));
    if (s.end.reason === 'complete') lines.push(`checksum  ${s.checksumOk ? 'ok' : 'MISMATCH'}`);
  }
  if (!view.ok) lines.push(`(no WebGL here: decoding only)`);
  return lines.join('\n');
}

function showProgress(s) {
  const total = s && s.hello ? s.hello.bytes : 0;
  $('progress').value = total ? Math.min(s.bytes / total, 1) : 0;
}

function setStatus(text, isError = false) {
  $('stats').textContent = text;
  $('stats').classList.toggle('error', isError);
}

async function listModels() {
  const server = $('server').value.trim();
  const select = $('model');
  const r = await fetch(httpBase(server) + '/v1/models', {
    headers: $('server').dataset.token ? { Authorization: 'Bearer ' + $('server').dataset.token } : {},
  });
  if (!r.ok) throw new Error(`${httpBase(server)}/v1/models: ${r.status} ${await r.text()}`);
  const { models } = await r.json();
  const wanted = params.get('model') || select.value;
  select.replaceChildren(...models.map((m) => {
    const o = new Option(m.state === 'ready' ? `${m.id} (${fmt(m.full_faces)} faces, ${fmt(m.bytes / 1000)} kB)`
      : `${m.id} (${m.state})`, m.id);
    o.disabled = m.state === 'failed';
    return o;
  }));
  if (wanted && !models.some((m) => m.id === wanted)) {
    // Not listed (a typo, or a model the server does not have): try it anyway, and let the
    // server say why it refuses it.
    select.add(new Option(`${wanted} (not listed)`, wanted));
  }
  if (wanted) select.value = wanted;
}

async function startStream() {
  const options = {
    server: $('server').value.trim(),
    model: $('model').value || params.get('model'),
    token: $('server').dataset.token || undefined,
    rate: Number($('rate').value) || 0,
    maxFaces: Number($('faces').value) || 0,
    morphMs: Math.max(0, Number($('morph').value) || 0),
    stopAfter: Number(params.get('stopafter')) || 0,
    sliceMs: params.has('slice') ? Math.max(0, Number(params.get('slice')) || 0) : undefined,
  };
  if (!options.model) throw new Error('no model: press List, or give ?model=ID');
  $('go').disabled = true;
  $('stop').disabled = false;
  $('lodrow').hidden = true;
  session = new Session(options);
  const s = session;
  try {
    await s.run();
    setStatus(statsText(s));
    const lod = $('lod');
    lod.max = String(s.batchFaces.length - 1);
    lod.value = lod.max;
    $('lodtext').textContent = `${s.batchFaces.length - 1} batches`;
    $('lodrow').hidden = false;
    return s;
  } finally {
    $('go').disabled = false;
    $('stop').disabled = true;
  }
}

async function report(url, summary) {
  await fetch(url, { method: 'POST', body: JSON.stringify(summary) });
}

function summary(s, error) {
  const m = s && s.decoder && s.decoder.head ? s.decoder.mesh : null;
  return {
    ok: !error, error: error ? String(error.message || error) : null,
    model: s ? s.options.model : null, hello: s ? s.hello : null, end: s ? s.end : null,
    bytes: s ? s.bytes : 0, batches: s ? s.batches : 0, checksumOk: s ? s.checksumOk ?? null : null,
    faces: m ? m.faceCount : 0, vertices: m ? m.vertexCount : 0,
    baseMs: s ? s.baseMs : null, seconds: s ? s.seconds : null, morphs: s ? s.morphs : 0,
    connections: s ? s.connections : 0,
    // While streaming: the turns the decoder gave the page, its longest run, the longest
    // frame (uploads and draw) and the page's longest task (null where the browser cannot tell).
    decodeTurns: s ? s.decodeTurns : 0, longestSliceMs: s ? s.longestSliceMs : null,
    longestDrawMs: s ? s.longestDrawMs : null, longestTaskMs,
    webgl: view.ok, webglError: view.webglError || null, framesRendered: view.frames,
    // Face indices uploaded while streaming, against re-uploading every face drawn each time.
    uploadedFaceInts: s ? s.uploadedFaceInts : 0, drawnFaceInts: s ? s.drawnFaceInts : 0,
  };
}

// --- start-up ---------------------------------------------------------------------------------

// The page's longest task (the browser's Long Tasks API, where it has one): how long the page
// could not answer input.
let longestTaskMs = null;
if (typeof PerformanceObserver === 'function' &&
    (PerformanceObserver.supportedEntryTypes || []).includes('longtask')) {
  longestTaskMs = 0;
  new PerformanceObserver((list) => {
    // Only tasks that ran while a stream was shown (still running once its base mesh was
    // there): loading the page and Draco's WebAssembly take long tasks of their own.
    const s = session;
    if (!s || s.baseMs === null) return;
    const from = s.started + s.baseMs, to = s.end ? s.started + 1000 * s.seconds : Infinity;
    for (const e of list.getEntries()) {
      if (e.startTime + e.duration > from && e.startTime < to) {
        longestTaskMs = Math.max(longestTaskMs, e.duration);
      }
    }
  }).observe({ type: 'longtask' });
}

// Served by pmstream-server itself (--web: the page is under /web/), the server is the page's
// own host; from another web server, the usual port on the same machine.
const ownServer = location.pathname.startsWith('/web/') && location.host
  ? `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}` : null;
$('server').value = params.get('server') || ownServer || `ws://${location.hostname || '127.0.0.1'}:8080`;
if (params.get('token')) $('server').dataset.token = params.get('token');
if (params.has('rate')) {
  const rate = params.get('rate');
  if (![...$('rate').options].some((o) => o.value === rate)) $('rate').add(new Option(`${rate} B/s`, rate));
  $('rate').value = rate;
}
if (params.has('faces')) $('faces').value = params.get('faces');
if (params.has('morph')) $('morph').value = params.get('morph');
if (params.get('model')) $('model').add(new Option(params.get('model'), params.get('model')));

$('wire').addEventListener('change', () => view.setWireframe($('wire').checked));
$('list').addEventListener('click', () => listModels().catch((e) => setStatus(String(e.message), true)));
$('panel').addEventListener('submit', (e) => {
  e.preventDefault();
  startStream().catch((error) => setStatus(`${statsText(session)}\n\n${error.message}`, true));
});
$('stop').addEventListener('click', () => {
  // The server ends the stream after its frame in progress; what arrived stays on screen.
  if (session) session.abort.abort();
});
$('lod').addEventListener('change', () => {
  if (!session) return;
  const k = Number($('lod').value);
  const lod = session.showLod(k);
  $('lodtext').textContent = `${k} batches, ${fmt(lod.faces)} faces (${lod.moveMs.toFixed(1)} ms)`;
});

function frame(now) {
  if (session) {
    const t0 = performance.now();
    session.animate(now);
    if (!session.end) setStatus(statsText(session));
    showProgress(session);
    view.render();
    if (!session.end) session.longestDrawMs = Math.max(session.longestDrawMs, performance.now() - t0);
  } else {
    view.render();
  }
  requestAnimationFrame(frame);
}
requestAnimationFrame(frame);

if (params.get('auto') === '1') {
  (async () => {
    let s = null;
    let out;
    try {
      await listModels();
      s = await startStream();
      // Wait for the last geomorph to land, then check a coarser LOD and come back.
      await s.settled();
      out = summary(s, null);
      out.displayedMatchesTarget = s.shownMatchesDecoder();
      const half = Math.floor((s.batchFaces.length - 1) / 2);
      out.lod = s.showLod(half);
      out.lodExpectedFaces = s.batchFaces[half];
      await s.settled();
      out.lodShownMatches = s.shownMatchesDecoder();
      out.lodBack = s.showLod(s.batchFaces.length - 1);
      await s.settled();
      out.finalChecksum = (Number(s.decoder.checksum()) >>> 0).toString(16).padStart(8, '0');
      out.lodBackMatches = s.shownMatchesDecoder();
      out.morphMs = s.morphMs;
      out.lodMorphs = s.morphs - out.morphs;
      out.view = view.snapshot(false);
      if (params.get('pictures')) {
        // Pictures of the LODs after the given batch counts (for the documentation).
        out.pictures = [];
        for (const k of params.get('pictures').split(',').map(Number)) {
          const lod = s.showLod(Math.min(k, s.batchFaces.length - 1));
          await s.settled();
          out.pictures.push({ ...lod, png: view.snapshot(true).picture });
        }
      }
    } catch (error) {
      out = summary(s || session, error);
      setStatus(`${session ? statsText(session) : ''}\n\n${error.message}`, true);
    }
    if (params.get('report')) await report(params.get('report'), out);
  })();
}
