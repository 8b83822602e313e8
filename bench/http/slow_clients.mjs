// Slow and stalled clients: CLIENTS connections that each send half a request line and then
// nothing, while /api/v1/health is asked REQUESTS times, each over a fresh connection.
// Prints its latency percentiles (the goal: p99 ≤ 100 ms while they hang).
//   node bench/http/slow_clients.mjs [CLIENTS] [REQUESTS]   (MIEN_BIN, default build/bin/mien)
import net from 'node:net';
import { percentile, request, startServer } from './lib.mjs';

const clients = Number(process.argv[2] || 200);
const requests = Number(process.argv[3] || 200);
const server = await startServer(process.env.MIEN_BIN || 'build/bin/mien', ['--threads', process.env.THREADS || '64']);
const stalled = [];
try {
  const baseline = [];
  for (let i = 0; i < requests; ++i) baseline.push((await request(server.base, '/api/v1/health')).ms);
  for (let i = 0; i < clients; ++i)
    stalled.push(await new Promise((resolve, reject) => {
      const socket = net.connect(server.port, '127.0.0.1', () => {
        socket.write('GET /api/v1/hea');
        resolve(socket);
      });
      socket.on('error', reject);
    }));
  await new Promise((r) => setTimeout(r, 300));
  const during = [];
  let failed = 0;
  for (let i = 0; i < requests; ++i) {
    try {
      during.push((await request(server.base, '/api/v1/health', { timeoutMs: 15000 })).ms);
    } catch {
      ++failed;
    }
  }
  const row = (name, v) =>
    `${name}: p50 ${percentile(v, 50).toFixed(2)} ms, p95 ${percentile(v, 95).toFixed(2)} ms, ` +
    `p99 ${percentile(v, 99).toFixed(2)} ms, max ${Math.max(...v).toFixed(2)} ms`;
  console.log(row('health, no stalled clients', baseline));
  console.log(row(`health, ${clients} stalled clients`, during) + `, ${failed} failed`);
} finally {
  for (const s of stalled) s.destroy();
  server.stop();
}
