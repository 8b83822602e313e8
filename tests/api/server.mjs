// A real `mien serve` on a free loopback port for the Node API checks and the HTTP benchmarks,
// with a scratch data directory; stop() ends it and removes the directory.
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

export async function startServer(mien, args = []) {
  const data = mkdtempSync(join(tmpdir(), 'mien-api-'));
  const child = spawn(mien, ['serve', '--port', '0', '--data', data, ...args], { stdio: ['ignore', 'ignore', 'pipe'] });
  const port = await new Promise((resolve, reject) => {
    let log = '';
    child.stderr.on('data', (chunk) => {
      log += chunk;
      const m = /listening on http:\/\/127\.0\.0\.1:(\d+)/.exec(log);
      if (m) resolve(Number(m[1]));
    });
    child.on('exit', (code) => reject(new Error(`mien serve exited with ${code}: ${log}`)));
  });
  return {
    port,
    pid: child.pid,
    base: `http://127.0.0.1:${port}`,
    stop() {
      child.kill('SIGTERM');
      rmSync(data, { recursive: true, force: true });
    },
  };
}
