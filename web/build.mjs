// Bundles src/main.ts, src/solver_worker.ts, src/live_worker.ts and the
// <spacetime-demo> element (src/element/spacetime_demo.ts, which takes its
// stylesheets as text) with esbuild into dist/, and copies index.html,
// embed-example.html, style.css and the two wasm-pack outputs
// (pkg/spacetime_bg.wasm, the solvers; pkg-live/spacetime_live_bg.wasm, the
// solvers plus the engine, fetched only by the engine worker) next to them.
// dist/ is a static folder: any static file server can serve it.
import { build } from 'esbuild';
import { copyFile, mkdir, rm, stat } from 'node:fs/promises';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const dist = join(here, 'dist');
const wasm = join(here, 'pkg', 'spacetime_bg.wasm');
const liveWasm = join(here, 'pkg-live', 'spacetime_live_bg.wasm');

for (const [file, how] of [
  [wasm, 'wasm_env wasm-pack build crate --target web --release --weak-refs --out-dir ../web/pkg'],
  [liveWasm, 'scripts/build_live.sh'],
]) {
  try {
    await stat(file);
  } catch {
    console.error(`${file} is missing: build the wasm package first:\n  source scripts/env.sh && ${how}`);
    process.exit(1);
  }
}

await rm(dist, { recursive: true, force: true });
await mkdir(dist, { recursive: true });
await build({
  entryPoints: {
    main: join(here, 'src/main.ts'),
    solver_worker: join(here, 'src/solver_worker.ts'),
    live_worker: join(here, 'src/live_worker.ts'),
    'spacetime-demo': join(here, 'src/element/spacetime_demo.ts'),
  },
  loader: { '.css': 'text' },
  outdir: dist,
  bundle: true,
  format: 'esm',
  target: ['es2022'],
  minify: true,
  sourcemap: true,
  legalComments: 'none',
  logLevel: 'info',
});
for (const f of ['index.html', 'embed-example.html', 'style.css']) await copyFile(join(here, f), join(dist, f));
await copyFile(wasm, join(dist, 'spacetime_bg.wasm'));
await copyFile(liveWasm, join(dist, 'spacetime_live_bg.wasm'));
console.log(`built ${dist}`);
