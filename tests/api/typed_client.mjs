// A client generated from the served OpenAPI document: openapi-typescript makes its types,
// tests/api/typed-client/example.ts must type-check against them (tsc --strict), and the
// compiled script must then work against the same real server.
//   node typed_client.mjs WORK_DIR   (MIEN_BIN names the mien binary)
import { execFileSync } from 'node:child_process';
import { copyFileSync, mkdirSync, rmSync, writeFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';
import assert from 'node:assert/strict';
import openapiTS, { astToString } from 'openapi-typescript';
import { startServer } from './server.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const work = process.argv[2];
const mien = process.env.MIEN_BIN;
assert.ok(work && mien, 'usage: MIEN_BIN=… node typed_client.mjs WORK_DIR');
rmSync(work, { recursive: true, force: true });
mkdirSync(work, { recursive: true });

const server = await startServer(mien);
try {
  const base = server.base;
  const document = await (await fetch(`${base}/api/v1/openapi.json`)).json();
  writeFileSync(join(work, 'mien-api.d.ts'), astToString(await openapiTS(document)));
  copyFileSync(join(here, 'typed-client/example.ts'), join(work, 'example.ts'));
  writeFileSync(join(work, 'package.json'), '{"type": "module"}');
  const tsc = join(here, '../node_modules/.bin/tsc');
  execFileSync(tsc, ['--strict', '--noEmitOnError', '--target', 'es2022', '--module', 'es2022', '--moduleResolution',
    'bundler', '--lib', 'es2022,dom', '--skipLibCheck', '--outDir', join(work, 'out'), join(work, 'example.ts')],
  { stdio: 'inherit' });
  const { run } = await import(pathToFileURL(join(work, 'out/example.js')).href);
  const result = JSON.parse(await run(base));
  assert.deepEqual(result, { patched: 200, jaw: 12, added: 201, frames: [10], refused: 422, pointer: '/jawangle' });
  console.log('typed client: generated, type-checked and ran:', JSON.stringify(result));
} finally {
  server.stop();
}
