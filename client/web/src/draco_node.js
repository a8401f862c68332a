// Loads the Draco decoder that three.js ships (examples/jsm/libs/draco) in node.
// The browser loader is the viewer's job; the decoder (pm_decode.js) takes an initialized
// Draco module from either.
import fs from 'node:fs';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';

let cached = null;

/** Resolves to an initialized Draco decoder module (the Emscripten instance); cached. */
export async function loadDracoNode() {
  if (cached) return cached;
  cached = (async () => {
    const dir = fileURLToPath(new URL('../node_modules/three/examples/jsm/libs/draco/', import.meta.url));
    const src = fs.readFileSync(dir + 'draco_wasm_wrapper.js', 'utf8');
    const module = { exports: {} };
    new Function('module', 'exports', 'require', '__dirname', src)(
      module, module.exports, createRequire(dir), dir);
    return module.exports({ wasmBinary: fs.readFileSync(dir + 'draco_decoder.wasm') });
  })();
  try {
    return await cached;
  } catch (e) {
    cached = null;
    throw e;
  }
}
