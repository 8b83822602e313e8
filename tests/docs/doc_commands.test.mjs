// Every ```sh block of README.md and docs/*.md, run as it is written, so that the documentation
// cannot drift from the code. The blocks run in order in a scratch directory that links the
// checkout's build/, docs/, script/, docker/, core/, web/ and tests/, with a real `mien serve` on
// a free port standing in for http://localhost:8080 (the one change made to the text). A comment line just
// before a block changes how it runs:
//   <!-- doc-test: server stopped -->     the server is stopped for the block, then restarted
//   <!-- doc-test: set-up: … -->           the README's set-up block (see the last test)
//   <!-- doc-test: not run: REASON -->     not runnable here; the reason is printed
//   node --test tests/docs/doc_commands.test.mjs     (needs build/bin/mien)
import assert from 'node:assert/strict';
import { execFileSync, spawn } from 'node:child_process';
import { mkdtempSync, readFileSync, readdirSync, rmSync, symlinkSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { after, before, describe, test } from 'node:test';

const root = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
const mien = process.env.MIEN_BIN || join(root, 'build/bin/mien');
const files = ['README.md', ...readdirSync(join(root, 'docs')).filter((f) => f.endsWith('.md')).map((f) => `docs/${f}`)];

// The ```sh blocks of a Markdown file, each with the directive just before it (if any).
function blocks(file) {
  const lines = readFileSync(join(root, file), 'utf8').split('\n');
  const out = [];
  let directive = null;
  for (let i = 0; i < lines.length; i++) {
    const m = /^<!-- doc-test: (.*) -->$/.exec(lines[i].trim());
    if (m) {
      directive = m[1];
      continue;
    }
    if (lines[i].trim() === '```sh') {
      const start = i + 1;
      let end = start;
      while (end < lines.length && lines[end].trim() !== '```') end++;
      out.push({ file, line: start, text: lines.slice(start, end).join('\n'), directive });
      i = end;
    }
    if (lines[i].trim() !== '') directive = null;
  }
  return out;
}

const freePort = () =>
  new Promise((resolvePort) => {
    const s = createServer().listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolvePort(port));
    });
  });

async function waitForHealth(port, child, log) {
  for (let i = 0; i < 300; i++) {
    try {
      const r = await fetch(`http://127.0.0.1:${port}/api/v1/health`);
      if (r.ok) return;
    } catch {
      // not yet
    }
    if (child.exitCode !== null) break;
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`the server did not answer on ${port}: ${log()}`);
}

let scratch;
let port;
let server;
let serverLog = '';
async function startServer() {
  server = spawn(mien, ['serve', '--port', String(port), '--data', 'var'], { cwd: scratch, stdio: ['ignore', 'ignore', 'pipe'] });
  server.stderr.on('data', (d) => (serverLog += d));
  await waitForHealth(port, server, () => serverLog);
}
async function stopServer() {
  server.kill('SIGTERM');
  await new Promise((r) => (server.exitCode !== null ? r() : server.once('exit', r)));
}

before(async () => {
  scratch = mkdtempSync(join(tmpdir(), 'mien-docs-'));
  for (const dir of ['build', 'docs', 'script', 'docker', 'core', 'web', 'tests']) symlinkSync(join(root, dir), join(scratch, dir));
  port = await freePort();
  await startServer();
});
after(async () => {
  if (server) await stopServer();
  rmSync(scratch, { recursive: true, force: true });
});

function run(block) {
  const text = block.text.replaceAll('localhost:8080', `127.0.0.1:${port}`);
  try {
    return execFileSync('bash', ['-euo', 'pipefail', '-c', text], {
      cwd: scratch,
      encoding: 'utf8',
      timeout: 120000,
      stdio: ['ignore', 'pipe', 'pipe'],
    });
  } catch (e) {
    assert.fail(`${block.file}:${block.line} failed (status ${e.status}):\n${text}\n--- stderr:\n${e.stderr}`);
  }
}

describe('the commands in the documentation', () => {
  const all = files.flatMap(blocks);
  test('there are blocks to run in the README and in docs/', () => {
    assert.ok(all.some((b) => b.file === 'README.md'));
    assert.ok(all.some((b) => b.file === 'docs/api.md'));
    assert.ok(all.some((b) => b.file === 'docs/operations.md'));
  });
  for (const block of all) {
    const name = `${block.file}:${block.line}`;
    if (block.directive?.startsWith('not run:')) {
      test(`${name} (${block.directive})`, { skip: block.directive }, () => {});
      continue;
    }
    if (block.directive?.startsWith('set-up:')) continue; // the last test
    test(name, async () => {
      if (block.directive === 'server stopped') await stopServer();
      try {
        run(block);
      } finally {
        if (block.directive === 'server stopped') await startServer();
      }
    });
  }

  // README's set-up: `script/test` is the suite this test belongs to (.ci/run calls it on every
  // change); `script/server` is run as written, on a free port, and must serve the editor.
  test('README.md set-up: script/server serves the editor and the API', async () => {
    const setup = all.find((b) => b.directive?.startsWith('set-up:'));
    assert.match(setup.text, /^script\/test\b/m);
    assert.match(setup.text, /^script\/server\b/m);
    const serverPort = await freePort();
    let log = '';
    const child = spawn(join(root, 'script/server'), [], {
      cwd: root,
      env: { ...process.env, MIEN_PORT: String(serverPort), MIEN_DATA: join(scratch, 'script-server-data') },
      stdio: ['ignore', 'ignore', 'pipe'],
      detached: true,
    });
    child.stderr.on('data', (d) => (log += d));
    try {
      await waitForHealth(serverPort, child, () => log);
      const page = await (await fetch(`http://127.0.0.1:${serverPort}/`)).text();
      assert.match(page, /<title>Mien/);
    } finally {
      process.kill(-child.pid, 'SIGTERM');
      await new Promise((r) => (child.exitCode !== null ? r() : child.once('exit', r)));
    }
  });
});
