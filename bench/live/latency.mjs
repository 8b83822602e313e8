// The live channel's timing against a real `mien serve` on loopback (docs/performance.md,
// "The live channel"):
//   - transport: a WebSocket message's round trip against an HTTP request's on a kept-alive
//     connection (what "HTTP streaming", a streamed answer plus posted chunks, pays per chunk);
//   - text: from the last piece of a clause to its first audio chunk and to the first frame whose
//     mouth moves;
//   - interrupt: from `interrupt` to `interrupted`, to the mouth at rest, and that no audio follows;
//   - capacity: N streams speaking at once, each frame and audio chunk on time; the largest N
//     that holds;
//   - audio in: a recording sent as a microphone sends it (20 ms chunks in real time), from each
//     sound's chunk to the frame and viseme that show it; and N streams hearing at once.
//   node bench/live/latency.mjs [RUNS]   (tests/node_modules has ws, for Node 18 and 20)
import http from 'node:http';
import { createRequire } from 'node:module';
import { percentile, startServer } from '../http/lib.mjs';
import { pcmChunk, testRecording } from './lib.mjs';

const require = createRequire(new URL('../../tests/package.json', import.meta.url));
const WebSocket = globalThis.WebSocket ?? require('ws');
const runs = Number(process.argv[2] || 40);
const server = await startServer(process.env.MIEN_BIN || 'build/bin/mien', ['--max-live', '256']);
const base = `http://127.0.0.1:${server.port}`;
const agent = new http.Agent({ keepAlive: true, maxSockets: 1 });

function call(path, { method = 'GET', headers = {}, body } = {}) {
  return new Promise((resolve, reject) => {
    const started = process.hrtime.bigint();
    const req = http.request(`${base}${path}`, { method, headers, agent }, (res) => {
      const chunks = [];
      res.on('data', (c) => chunks.push(c));
      res.on('end', () => resolve({ status: res.statusCode, body: Buffer.concat(chunks).toString(),
                                    ms: Number(process.hrtime.bigint() - started) / 1e6 }));
    });
    req.on('error', reject);
    if (body !== undefined) req.write(body);
    req.end();
  });
}

async function session() {
  const r = await call('/api/v1/sessions', { method: 'POST', body: '{}', headers: { 'Content-Type': 'application/json' } });
  return JSON.parse(r.body);
}

const now = () => Number(process.hrtime.bigint()) / 1e6;  // ms

// A stream whose messages are queued for `next(type)`.
function open(s) {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(`ws://127.0.0.1:${server.port}/api/v1/sessions/${s.id}/live`, ['mien.live.v1', `bearer.${s.token}`]);
    ws.binaryType = 'arraybuffer';
    const stream = { ws, messages: [], waiting: [], opened: 0 };
    ws.onmessage = (event) => {
      const m = typeof event.data === 'string' ? JSON.parse(event.data) : { type: 'audio', bytes: event.data };
      m.arrived = now();
      if (m.type === 'ready') stream.opened = m.arrived;
      stream.messages.push(m);
      stream.waiting = stream.waiting.filter((w) => !w(m));
      if (m.type === 'ready') resolve(stream);
    };
    ws.onerror = () => reject(new Error('the live channel failed'));
  });
}
const next = (stream, test, timeoutMs = 10000) =>
  new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('timed out')), timeoutMs);
    stream.waiting.push((m) => (test(m) ? (clearTimeout(timer), resolve(m), true) : false));
  });
const send = (stream, message) => stream.ws.send(JSON.stringify(message));
// A message already here, or the next one to come.
const had = (stream, test, timeoutMs) => {
  const found = stream.messages.find(test);
  return found ? Promise.resolve(found) : next(stream, test, timeoutMs);
};

function report(name, values) {
  console.log(`${name.padEnd(58)} p50 ${percentile(values, 50).toFixed(1).padStart(6)} ms   p95 ${percentile(values, 95).toFixed(1).padStart(6)} ms   (${values.length})`);
}

try {
  // ---- transport ----
  const s = await session();
  const stream = await open(s);
  const ws = [], httpTimes = [];
  for (let i = 0; i < runs * 5; i++) {
    const t0 = now();
    send(stream, { type: 'configure' });
    await next(stream, (m) => m.type === 'configured');
    ws.push(now() - t0);
    const r = await call(`/api/v1/sessions/${s.id}/parameters`, { headers: { Authorization: `Bearer ${s.token}` } });
    if (r.status !== 200) throw new Error(`GET parameters: ${r.status}`);
    httpTimes.push(r.ms);
  }
  report('transport: a WebSocket message and its answer', ws);
  report('transport: an HTTP request on a kept-alive connection', httpTimes);

  // ---- text: last piece of a clause → first audio, first moving mouth ----
  const rest = stream.messages.find((m) => m.type === 'frame').parameters.jawangle;
  const toAudio = [], toMouth = [];
  const sentences = ['Hello there, how are you today?', 'We could meet at noon.', 'Maybe; let us see.', 'Thanks a lot!'];
  for (let i = 0; i < runs; i++) {
    const sentence = sentences[i % sentences.length];
    const pieces = sentence.split(/(?<= )/);
    for (const piece of pieces.slice(0, -1)) send(stream, { type: 'text', text: piece });
    await new Promise((r) => setTimeout(r, 20));
    const before = stream.messages.length;
    const t0 = now();
    send(stream, { type: 'text', text: pieces.at(-1) });
    const isNew = (m) => stream.messages.indexOf(m) >= before;
    const audio = next(stream, (m) => m.type === 'audio' && isNew(m));
    const mouth = next(stream, (m) => m.type === 'frame' && isNew(m) && m.parameters.jawangle !== rest);
    toAudio.push((await audio).arrived - t0);
    toMouth.push((await mouth).arrived - t0);
    await next(stream, (m) => m.type === 'idle', 20000);
  }
  report('text: last piece of a clause → its first audio chunk', toAudio);
  report('text: last piece of a clause → first frame whose mouth moves', toMouth);

  // ---- interrupt ----
  const toInterrupted = [], toRest = [];
  let audioAfter = 0;
  for (let i = 0; i < runs; i++) {
    send(stream, { type: 'text', text: 'This sentence is long enough to be cut off halfway through, and then some more words follow it. ' });
    await next(stream, (m) => m.type === 'speaking', 20000);
    await new Promise((r) => setTimeout(r, 300 + (i % 5) * 60));
    const t0 = now();
    send(stream, { type: 'interrupt' });
    const interrupted = await next(stream, (m) => m.type === 'interrupted');
    toInterrupted.push(interrupted.arrived - t0);
    const still = await next(stream, (m) => m.type === 'frame' && m.arrived > t0 && m.parameters.jawangle === rest);
    toRest.push(still.arrived - t0);
    const mark = stream.messages.indexOf(interrupted);
    await new Promise((r) => setTimeout(r, 200));
    audioAfter += stream.messages.slice(mark).filter((m) => m.type === 'audio').length;
  }
  report('interrupt → interrupted', toInterrupted);
  report('interrupt → the first frame with the mouth at rest', toRest);
  console.log(`interrupt: audio chunks after 'interrupted': ${audioAfter} in ${runs} interrupts`);
  stream.ws.close();

  // ---- capacity: N streams talking at once ----
  // A stream holds when every frame comes within 2.5 frame periods of the one before, and
  // every audio chunk arrives before it is due (its stream time, on the client's clock).
  const text = 'The quick brown fox jumps over the lazy dog, and then it runs away into the woods. ';
  let largest = 0;
  for (const n of [4, 8, 16, 24, 32, 48, 64]) {
    const streams = await Promise.all(Array.from({ length: n }, async () => open(await session())));
    const seconds = 8;
    const started = now();
    for (const st of streams) send(st, { type: 'text', text: text.repeat(3) });
    await new Promise((r) => setTimeout(r, seconds * 1000));
    let worstGap = 0, lateAudio = 0, frames = 0;
    for (const st of streams) {
      const during = st.messages.filter((m) => m.arrived >= started + 500);
      const fr = during.filter((m) => m.type === 'frame');
      frames += fr.length;
      for (let i = 1; i < fr.length; i++) worstGap = Math.max(worstGap, fr[i].arrived - fr[i - 1].arrived);
      for (const m of during.filter((x) => x.type === 'audio')) {
        const t = new DataView(m.bytes).getFloat64(4, true);
        if (m.arrived > st.opened + t * 1000 + 5) ++lateAudio;
      }
      st.ws.close();
    }
    const holds = worstGap < 2.5 * (1000 / 30) && lateAudio === 0;
    console.log(`capacity: ${String(n).padStart(2)} text streams: ${(frames / n / (seconds - 0.5)).toFixed(1)} frames/s each, ` +
                `worst gap ${worstGap.toFixed(0)} ms, late audio chunks ${lateAudio}: ${holds ? 'holds' : 'does not hold'}`);
    if (!holds) break;
    largest = n;
    await new Promise((r) => setTimeout(r, 500));
  }
  console.log(`capacity: the largest number of text streams that keeps real time: ${largest}`);

  // ---- audio in ----
  // The recording (a mono 16-bit WAV) after half a second of quiet, and again, in 20 ms chunks
  // sent at the pace they are recorded. sent[k] is when chunk k went.
  const { rate, samples: speech } = testRecording();
  const quiet = new Int16Array(Math.round(rate * 0.5));
  const recording = new Int16Array(quiet.length * 2 + speech.length * 2);
  recording.set(speech, quiet.length);
  recording.set(speech, quiet.length * 2 + speech.length);
  const step = Math.round(rate * 0.02);
  async function speak(st) {
    const sent = [];
    const began = now();
    for (let k = 0; k * step < recording.length; k++) {
      const chunk = pcmChunk(recording.subarray(k * step, (k + 1) * step), (k * step) / rate, rate);
      const due = began + (((k + 1) * step) / rate) * 1000;
      await new Promise((r) => setTimeout(r, Math.max(0, due - now())));
      st.ws.send(chunk);
      sent.push(now());
    }
    send(st, { type: 'flush' });
    return sent;
  }
  // Each viseme's delay: its arrival against the sending of the chunk that holds its sound.
  function heardDelays(st, sent) {
    const listening = st.messages.find((m) => m.type === 'listening');
    const delays = [];
    for (const v of st.messages.filter((m) => m.type === 'viseme' && m.viseme !== 'sil')) {
      const k = Math.floor(((v.t - listening.start) * rate) / step);
      if (k >= 0 && k < sent.length) delays.push(v.arrived - sent[k]);
    }
    return delays;
  }
  const toSound = [], toViseme = [];
  for (let i = 0; i < Math.max(3, runs / 8); i++) {
    const st = await open(await session());
    const rest = st.messages.find((m) => m.type === 'frame')?.parameters.jawangle ?? 0;
    const speaking = speak(st);
    const onset = Math.floor(quiet.length / step);  // the chunk where the speech begins
    const sent = await speaking;
    await had(st, (m) => m.type === 'heard', 20000);
    await new Promise((r) => setTimeout(r, 300));
    const moving = st.messages.find((m) => m.type === 'frame' && m.arrived > sent[onset] && Math.abs(m.parameters.jawangle - rest) > 0.5);
    toSound.push(moving.arrived - sent[onset]);
    toViseme.push(...heardDelays(st, sent));
    st.ws.close();
  }
  report('audio in: the chunk where speech begins → first moving mouth', toSound);
  report("audio in: each sound's chunk → the viseme event that shows it", toViseme);

  let largestAudio = 0;
  for (const n of [2, 4, 8, 12, 16, 24, 32]) {
    const streams = await Promise.all(Array.from({ length: n }, async () => open(await session())));
    const sents = await Promise.all(streams.map((st) => speak(st)));
    await Promise.all(streams.map((st) => had(st, (m) => m.type === 'heard', 30000)));
    await new Promise((r) => setTimeout(r, 300));
    let worstGap = 0;
    const delays = [];
    streams.forEach((st, i) => {
      const fr = st.messages.filter((m) => m.type === 'frame' && m.arrived >= sents[i][0] + 500);
      for (let f = 1; f < fr.length; f++) worstGap = Math.max(worstGap, fr[f].arrived - fr[f - 1].arrived);
      delays.push(...heardDelays(st, sents[i]));
      st.ws.close();
    });
    const p95 = percentile(delays, 95);
    const holds = worstGap < 2.5 * (1000 / 30) && p95 <= 200;
    console.log(`capacity: ${String(n).padStart(2)} audio streams: worst frame gap ${worstGap.toFixed(0)} ms, ` +
                `sound → viseme p95 ${p95.toFixed(0)} ms: ${holds ? 'holds' : 'does not hold'}`);
    if (!holds) break;
    largestAudio = n;
    await new Promise((r) => setTimeout(r, 500));
  }
  console.log(`capacity: the largest number of audio streams that keeps real time: ${largestAudio}`);
} finally {
  agent.destroy();
  await server.stop();
}
