// A server that runs for months (issue #29): RECOGNITIONS (default 2000) speech jobs from
// recordings, with a transcript and without, each in a session of its own that is then deleted,
// and MODELS (default 500) avatar uploads, each read, its mapping replaced, a session drawn on it,
// then deleted. The server's resident memory after the first 100 recognitions (and their share of
// models) is the baseline; the goal: within 5% of it at the end.
//   node bench/http/memory.mjs [RECOGNITIONS] [MODELS]   (MIEN_BIN, default build/bin/mien;
//   the recordings are made with `mien speak`, the avatar with build/bin/make_test_avatar --tiny)
import { execFileSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { request, residentMiB, startServer } from './lib.mjs';

const recognitions = Number(process.argv[2] || 2000);
const models = Number(process.argv[3] || 500);
const mien = process.env.MIEN_BIN || 'build/bin/mien';
const scratch = mkdtempSync(join(tmpdir(), 'mien-memory-'));
const sentences = ['Bob bought a big map of Paris.', 'Thank you very much.', 'Would you like a cup of tea?'];
const recordings = sentences.map((text, i) => {
  const file = join(scratch, `say-${i}.wav`);
  execFileSync(mien, ['speak', text, '--voice', i % 2 ? 'en' : 'en-us', '--out', file]);
  return { text, wav: readFileSync(file) };
});
execFileSync(join(mien, '..', 'make_test_avatar'), ['--tiny', scratch]);
const avatar = readFileSync(join(scratch, 'tiny.glb'));

const server = await startServer(mien, ['--threads', '8']);
const base = server.base;
const failures = {};
const fail = (what, status) => { failures[`${what} ${status}`] = (failures[`${what} ${status}`] || 0) + 1; };

function form(fields) {
  const boundary = `mien${Math.random().toString(16).slice(2)}`;
  const parts = [];
  for (const [name, value] of Object.entries(fields)) {
    const head = value.file
      ? `--${boundary}\r\nContent-Disposition: form-data; name="${name}"; filename="${value.file}"\r\nContent-Type: audio/wav\r\n\r\n`
      : `--${boundary}\r\nContent-Disposition: form-data; name="${name}"\r\n\r\n`;
    parts.push(Buffer.from(head), value.file ? value.bytes : Buffer.from(String(value)), Buffer.from('\r\n'));
  }
  parts.push(Buffer.from(`--${boundary}--\r\n`));
  return { body: Buffer.concat(parts), type: `multipart/form-data; boundary=${boundary}` };
}

async function recognise(i) {
  const made = await request(base, '/api/v1/sessions', { method: 'POST', body: '{}' });
  if (made.status !== 201) return fail('session', made.status);
  const s = JSON.parse(made.body);
  const auth = { Authorization: `Bearer ${s.token}` };
  const r = recordings[i % recordings.length];
  const fields = { audio: { file: 'say.wav', bytes: r.wav } };
  if (i % 2 === 0) fields.transcript = r.text;  // aligned, then free, in turn
  const { body, type } = form(fields);
  const posted = await request(base, `/api/v1/sessions/${s.id}/speech`, { method: 'POST', headers: { ...auth, 'Content-Type': type }, body });
  if (posted.status !== 202) fail('speech', posted.status);
  else {
    const job = JSON.parse(posted.body).id;
    for (;;) {
      const status = JSON.parse((await request(base, `/api/v1/jobs/${job}`, { headers: auth })).body);
      if (status.state === 'done') break;
      if (status.state === 'failed') { fail('speech job', status.error || 'failed'); break; }
      await new Promise((resolve) => setTimeout(resolve, 20));
    }
  }
  const gone = await request(base, `/api/v1/sessions/${s.id}`, { method: 'DELETE', headers: auth });
  if (gone.status !== 204) fail('delete session', gone.status);
}

async function modelCycle() {
  const up = await request(base, '/api/v1/models?name=memory', { method: 'POST', headers: { 'Content-Type': 'model/gltf-binary' }, body: avatar });
  if (up.status !== 201) return fail('upload', up.status);
  const m = JSON.parse(up.body);
  const auth = { Authorization: `Bearer ${m.token}` };
  const mapping = await request(base, `/api/v1/models/${m.id}/mapping`);
  if (mapping.status !== 200) fail('mapping', mapping.status);
  const put = await request(base, `/api/v1/models/${m.id}/mapping`, { method: 'PUT', headers: { ...auth, 'Content-Type': 'application/json' }, body: mapping.body });
  if (put.status !== 200) fail('put mapping', put.status);
  const made = await request(base, '/api/v1/sessions', { method: 'POST', body: JSON.stringify({ model: m.id, parameters: { jawangle: 8 } }) });
  if (made.status !== 201) fail('session on model', made.status);
  else {
    const s = JSON.parse(made.body);
    const sauth = { Authorization: `Bearer ${s.token}` };
    const mesh = await request(base, `/api/v1/sessions/${s.id}/mesh?format=f32`, { headers: sauth });
    if (mesh.status !== 200) fail('mesh', mesh.status);
    const frame = await request(base, `/api/v1/sessions/${s.id}/frame.png?width=64&height=64`, { headers: sauth });
    if (frame.status !== 200) fail('frame', frame.status);
    await request(base, `/api/v1/sessions/${s.id}`, { method: 'DELETE', headers: sauth });
  }
  const gone = await request(base, `/api/v1/models/${m.id}`, { method: 'DELETE', headers: auth });
  if (gone.status !== 204) fail('delete model', gone.status);
}

const started = Date.now();
let modelsDone = 0, baseline = 0;
const samples = [];
for (let i = 0; i < recognitions; ++i) {
  await recognise(i);
  while (modelsDone < Math.round(((i + 1) * models) / recognitions)) { await modelCycle(); ++modelsDone; }
  if (i + 1 === 100) baseline = residentMiB(server.pid);
  if ((i + 1) % 250 === 0) {
    samples.push({ recognitions: i + 1, models: modelsDone, mib: residentMiB(server.pid) });
    console.log(`${i + 1} recognitions, ${modelsDone} models: ${samples.at(-1).mib.toFixed(1)} MiB resident`);
  }
}
const end = residentMiB(server.pid);
server.stop();
rmSync(scratch, { recursive: true, force: true });
console.log(JSON.stringify({ recognitions, models: modelsDone, seconds: (Date.now() - started) / 1000, baselineMiB: baseline, endMiB: end,
  growthPercent: (100 * (end - baseline)) / baseline, failures, samples }, null, 1));
process.exit(Object.keys(failures).length === 0 && end <= baseline * 1.05 ? 0 : 1);
