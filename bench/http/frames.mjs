// frame.png 512×512 over a fresh connection per request (as curl in a loop or Python urllib
// make them), against the same frame rendered and encoded in process (mien_bench_render's
// BM_SessionFramePng512) in the same run; and the server's resident memory after 10 and after
// 500 such requests with --threads 64.
//   node bench/http/frames.mjs [REQUESTS]   (run from the checkout, after building)
import { execFileSync } from 'node:child_process';
import { createSession, percentile, request, residentMiB, startServer } from './lib.mjs';

const requests = Number(process.argv[2] || 500);
const bin = process.env.MIEN_BUILD_BIN || 'build/bin';

function inProcess() {
  const out = execFileSync(`${bin}/mien_bench_render`, [
    '--benchmark_filter=BM_SessionFramePng512|BM_RenderSmooth|BM_Encode/0$',
    '--benchmark_format=json',
  ]);
  const results = {};
  for (const b of JSON.parse(out).benchmarks) results[b.run_name.split('/')[0]] = b;  // times in ms
  return results;
}

const server = await startServer(`${bin}/mien`, ['--threads', '64']);
try {
  const { id, auth } = await createSession(server.base);
  const path = `/api/v1/sessions/${id}/frame.png?width=512&height=512`;
  const times = [];
  let rssAfter10 = 0;
  for (let i = 0; i < requests; ++i) {
    const r = await request(server.base, path, { headers: auth });
    if (r.status !== 200 || r.body.subarray(1, 4).toString() !== 'PNG') throw new Error(`frame ${i}: ${r.status}`);
    times.push(r.ms);
    if (i === 9) rssAfter10 = residentMiB(server.pid);
  }
  const rssAfterAll = residentMiB(server.pid);
  const health = [];
  for (let i = 0; i < 200; ++i) health.push((await request(server.base, '/api/v1/health')).ms);
  const metrics = (await request(server.base, '/metrics')).body.toString();
  const renderers = /\nmien_renderers (\d+)/.exec(metrics)[1];
  const local = inProcess();
  const measured = times.slice(10, 210);  // 200 after the first 10 (which make the renderers)
  const p50 = percentile(measured, 50), p95 = percentile(measured, 95);
  const frame = local.BM_SessionFramePng512;
  console.log(`in process, per frame: render + encode p50 ${frame.p50_ms.toFixed(2)} ms, p95 ` +
              `${frame.p95_ms.toFixed(2)} ms (render alone ${local.BM_RenderSmooth.real_time.toFixed(2)} ms, ` +
              `PNG encode alone ${local.BM_Encode.real_time.toFixed(2)} ms, means)`);
  console.log(`frame.png over fresh connections (200 after the first 10): p50 ${p50.toFixed(2)} ms ` +
              `(${(p50 / frame.p50_ms).toFixed(2)}x in-process p50), p95 ${p95.toFixed(2)} ms ` +
              `(${(p95 / frame.p95_ms).toFixed(2)}x in-process p95)`);
  console.log(`first request ${times[0].toFixed(1)} ms; health over fresh connections p50 ` +
              `${percentile(health, 50).toFixed(2)} ms`);
  console.log(`resident memory: ${rssAfter10.toFixed(1)} MiB after 10, ${rssAfterAll.toFixed(1)} MiB after ` +
              `${requests} (${(rssAfterAll / rssAfter10).toFixed(3)}x); renderers: ${renderers}`);
} finally {
  server.stop();
}
