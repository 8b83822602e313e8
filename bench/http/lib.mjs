// What the HTTP benchmarks share: a real `mien serve` on a free loopback port, timing of
// requests over fresh connections, percentiles, and the server's resident memory.
import { readFileSync } from 'node:fs';
import http from 'node:http';

export { startServer } from '../../tests/api/server.mjs';

// One request on a connection of its own (no keep-alive agent): what curl in a loop does.
export function request(base, path, { method = 'GET', headers = {}, body, timeoutMs = 30000 } = {}) {
  return new Promise((resolve, reject) => {
    const started = process.hrtime.bigint();
    const req = http.request(`${base}${path}`, { method, headers, agent: false, timeout: timeoutMs }, (res) => {
      const chunks = [];
      res.on('data', (c) => chunks.push(c));
      res.on('end', () =>
        resolve({
          status: res.statusCode,
          headers: res.headers,
          body: Buffer.concat(chunks),
          ms: Number(process.hrtime.bigint() - started) / 1e6,
        }),
      );
    });
    req.on('timeout', () => req.destroy(new Error(`timed out after ${timeoutMs} ms`)));
    req.on('error', reject);
    if (body !== undefined) req.write(body);
    req.end();
  });
}

export function percentile(values, p) {
  const sorted = [...values].sort((a, b) => a - b);
  return sorted[Math.min(sorted.length - 1, Math.floor((p / 100) * sorted.length))];
}

export function residentMiB(pid) {
  const m = /VmRSS:\s+(\d+) kB/.exec(readFileSync(`/proc/${pid}/status`, 'utf8'));
  return Number(m[1]) / 1024;
}

export async function createSession(base, body = '{}') {
  const r = await request(base, '/api/v1/sessions', { method: 'POST', body });
  const s = JSON.parse(r.body);
  return { id: s.id, auth: { Authorization: `Bearer ${s.token}` } };
}
