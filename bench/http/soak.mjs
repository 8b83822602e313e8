// Soak: SECONDS (default 600) of mixed traffic at CONNECTIONS (default 32) against a real
// `mien serve`: parameter edits, key frames, frames, meshes, curves, event streams, export
// jobs, session creation, over kept-alive and fresh connections. Counts errors (any answer
// that is not the expected one, or no answer) and samples the server's resident memory; the
// goals: 0 errors, and memory after the first minute growing by less than 10%.
//   node bench/http/soak.mjs [SECONDS] [CONNECTIONS]   (MIEN_BIN, default build/bin/mien)
import http from 'node:http';
import { createSession, percentile, residentMiB, startServer } from './lib.mjs';

const seconds = Number(process.argv[2] || 600);
const connections = Number(process.argv[3] || 32);
const server = await startServer(process.env.MIEN_BIN || 'build/bin/mien', ['--threads', '64']);
const keptAlive = new http.Agent({ keepAlive: true, maxSockets: connections });

function call(path, { method = 'GET', headers = {}, body, fresh = false, timeoutMs = 30000 } = {}) {
  return new Promise((resolve, reject) => {
    const req = http.request(`${server.base}${path}`, { method, headers, agent: fresh ? false : keptAlive, timeout: timeoutMs },
      (res) => {
        const chunks = [];
        res.on('data', (c) => chunks.push(c));
        res.on('end', () => resolve({ status: res.statusCode, body: Buffer.concat(chunks) }));
      });
    req.on('timeout', () => req.destroy(new Error('timeout')));
    req.on('error', reject);
    if (body !== undefined) req.write(body);
    req.end();
  });
}

// An event stream held open for a while, with an edit made while it listens.
function stream(session) {
  return new Promise((resolve, reject) => {
    const req = http.request(`${server.base}/api/v1/sessions/${session.id}/events`,
      { headers: session.auth, agent: false }, (res) => {
        let seen = '';
        res.on('data', (c) => {
          seen += c;
          if (seen.includes('"changed":"parameters"')) { req.destroy(); resolve({ status: res.statusCode }); }
        });
        setTimeout(() => call(`/api/v1/sessions/${session.id}/parameters`,
          { method: 'PATCH', headers: session.auth, body: '{"smile": 0.25}' }).catch(reject), 200);
      });
    req.on('error', (e) => { if (e.code !== 'ECONNRESET') reject(e); });
    req.end();
  });
}

const counts = {}, errors = {}, latencies = {};
let errorCount = 0;
const expect = (name, status, wanted) => {
  counts[name] = (counts[name] || 0) + 1;
  if (!wanted.includes(status)) {
    ++errorCount;
    errors[`${name} ${status}`] = (errors[`${name} ${status}`] || 0) + 1;
  }
};

const deadline = Date.now() + seconds * 1000;
const memory = [];
const sampler = setInterval(() => memory.push({ t: (Date.now() - (deadline - seconds * 1000)) / 1000, mib: residentMiB(server.pid) }), 10000);

async function worker(k) {
  const session = await createSession(server.base);
  const s = `/api/v1/sessions/${session.id}`;
  let n = 0;
  while (Date.now() < deadline) {
    const op = (k + n++) % 20;
    const fresh = n % 4 === 0;  // a quarter over fresh connections
    const started = performance.now();
    let name = 'other';
    try {
      if (op < 6) {
        name = 'edit';
        const r = await call(`${s}/parameters`, { method: 'PATCH', headers: session.auth, fresh,
          body: JSON.stringify({ jawangle: (n % 25), smile: ((n % 10) / 10) }) });
        expect(name, r.status, [200]);
      } else if (op < 9) {
        name = 'frame';
        const r = await call(`${s}/frame.png?width=128&height=128&frame=${n % 20}`, { headers: session.auth, fresh });
        expect(name, r.status, [200]);
      } else if (op < 13) {
        name = 'mesh';
        const r = await call(`${s}/mesh?format=f32&frame=${n % 20}`, { headers: session.auth, fresh });
        expect(name, r.status, [200]);
      } else if (op < 15) {
        name = 'keyframe';
        const frame = (n * 7) % 40;
        const r = await call(`${s}/keyframes`, { method: 'POST', headers: session.auth, fresh,
          body: JSON.stringify({ frame, parameters: { jawangle: frame % 25 } }) });
        expect(name, r.status, [201, 422]);  // 422: a key already at that frame
      } else if (op < 16) {
        name = 'curves';
        const r = await call(`${s}/curves?parameters=jawangle,smile&to=40`, { headers: session.auth, fresh });
        expect(name, r.status, [200]);
      } else if (op < 17) {
        name = 'events';
        const r = await stream(session);
        expect(name, r.status, [200]);
      } else if (op < 18) {
        name = 'export';
        const r = await call(`${s}/exports`, { method: 'POST', headers: session.auth, fresh,
          body: '{"format": "gif", "width": 64, "height": 64, "from": 0, "to": 10}' });
        expect(name, r.status, [202]);
        if (r.status === 202) {
          const job = JSON.parse(r.body).id;
          let state = 'queued';
          for (let i = 0; i < 600 && (state === 'queued' || state === 'running'); ++i) {
            await new Promise((res) => setTimeout(res, 100));
            state = JSON.parse((await call(`/api/v1/jobs/${job}`, { headers: session.auth })).body).state;
          }
          expect('export done', state === 'done' ? 200 : 0, [200]);
          const file = await call(`/api/v1/jobs/${job}/result`, { headers: session.auth });
          expect('export result', file.status, [200]);
        }
      } else if (op < 19) {
        name = 'undo';
        const r = await call(`${s}/undo`, { method: 'POST', headers: session.auth, fresh });
        expect(name, r.status, [200, 409]);
      } else {
        name = 'new session';
        const other = await createSession(server.base);
        const r = await call(`/api/v1/sessions/${other.id}`, { method: 'DELETE', headers: other.auth, fresh });
        expect(name, r.status, [204]);
      }
    } catch (e) {
      expect(name, `no answer (${e.message})`, []);
    }
    (latencies[name] ||= []).push(performance.now() - started);
  }
}

try {
  await Promise.all(Array.from({ length: connections }, (_, k) => worker(k)));
} finally {
  clearInterval(sampler);
  memory.push({ t: seconds, mib: residentMiB(server.pid) });
  server.stop();
}
const afterMinute = memory.find((m) => m.t >= 60) || memory[0];
const last = memory[memory.length - 1];
console.log(`${seconds} s at ${connections} connections: ${Object.values(counts).reduce((a, b) => a + b, 0)} requests, ${errorCount} errors`);
for (const [name, c] of Object.entries(counts))
  console.log(`  ${name}: ${c}` + (latencies[name] ? `, p50 ${percentile(latencies[name], 50).toFixed(1)} ms, p99 ${percentile(latencies[name], 99).toFixed(1)} ms` : ''));
if (errorCount) console.log('  errors:', JSON.stringify(errors));
console.log(`resident memory: ${memory[0]?.mib.toFixed(1)} MiB at ${memory[0]?.t.toFixed(0)} s, ${afterMinute.mib.toFixed(1)} MiB at ` +
  `${afterMinute.t.toFixed(0)} s, ${last.mib.toFixed(1)} MiB at the end (${(100 * (last.mib / afterMinute.mib - 1)).toFixed(1)}% after the first minute)`);
process.exit(errorCount ? 1 : 0);
