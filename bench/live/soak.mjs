// The live channel's soak (issue 31): SECONDS (default 600) of STREAMS (default 8) live sessions
// against a real `mien serve`, each mixing text in pieces, a recording sent as a microphone sends
// it (20 ms chunks in real time), interrupts in the middle of both, and a fresh connection now and
// then. Counts errors (an `error` message, a close that is not ours, an expected message that does
// not come) and samples the server's resident memory; the goals: 0 errors, and memory after the
// first minute growing by less than 10% (docs/reliability.md).
//   node bench/live/soak.mjs [SECONDS] [STREAMS]   (MIEN_BIN, default build/bin/mien)
import { createRequire } from 'node:module';
import { request, residentMiB, startServer } from '../http/lib.mjs';
import { pcmChunk, testRecording } from './lib.mjs';

const require = createRequire(new URL('../../tests/package.json', import.meta.url));
const WebSocket = globalThis.WebSocket ?? require('ws');
const seconds = Number(process.argv[2] || 600);
const streams = Number(process.argv[3] || 8);
const server = await startServer(process.env.MIEN_BIN || 'build/bin/mien', []);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const createSession = async () => JSON.parse((await request(server.base, '/api/v1/sessions', { method: 'POST', body: '{}' })).body);

const { rate, samples: speech } = testRecording();
const step = Math.round(rate * 0.02);

const counts = { text: 0, audio: 0, interrupts: 0, reconnects: 0, frames: 0, recorded: 0 };
const errors = {};
const fail = (what) => (errors[what] = (errors[what] || 0) + 1);

function open(session) {
  return new Promise((resolve) => {
    const ws = new WebSocket(`ws://127.0.0.1:${server.port}/api/v1/sessions/${session.id}/live`, ['mien.live.v1', `bearer.${session.token}`]);
    ws.binaryType = 'arraybuffer';
    const s = { ws, messages: [], closedByUs: false };
    ws.onmessage = (e) => {
      if (typeof e.data !== 'string') return;
      const m = JSON.parse(e.data);
      if (m.type === 'frame') counts.frames++;
      else s.messages.push(m);
      if (m.type === 'error') fail(`error message: ${m.message}`);
      if (m.type === 'recorded') counts.recorded++;
      if (m.type === 'ready') resolve(s);
    };
    ws.onerror = () => {};
    ws.onclose = (e) => {
      if (!s.closedByUs) fail(`closed by the server: ${e.code} ${e.reason}`);
      resolve(null);
    };
  });
}
const waitFor = async (s, type, ms = 20000) => {
  const end = Date.now() + ms;
  while (Date.now() < end) {
    const at = s.messages.findIndex((m) => m.type === type);
    if (at >= 0) return s.messages.splice(0, at + 1).at(-1);
    await sleep(20);
  }
  fail(`no ${type} within ${ms} ms`);
  return null;
};

async function sendAudio(s, cutAfter) {
  const began = Date.now();
  const total = cutAfter ? Math.min(speech.length, Math.round(rate * cutAfter)) : speech.length;
  for (let k = 0; k * step < total; k++) {
    s.ws.send(pcmChunk(speech.subarray(k * step, (k + 1) * step), (k * step) / rate, rate));
    await sleep(Math.max(0, began + (((k + 1) * step) / rate) * 1000 - Date.now()));
  }
}

const deadline = Date.now() + seconds * 1000;
async function talker(index) {
  const session = await createSession();
  let s = await open(session);
  // Every stream hears audio at once first: each holds a recogniser's decoder (about 9 MB) while
  // it hears, and the pool keeps them for the next, so the first minute has the most there will be.
  await sendAudio(s, 1.0);
  s.ws.send(JSON.stringify({ type: 'flush' }));
  await waitFor(s, 'heard');
  await waitFor(s, 'idle');
  s.messages.length = 0;
  let round = 0;
  while (s && Date.now() < deadline) {
    round++;
    // Now and then recorded into the session (rarely enough that a session stays under its 100
    // clips, and what it stores does not pass for memory the server keeps).
    s.ws.send(JSON.stringify({ type: 'configure', record: round % 25 === 0 }));
    const choice = (index + round) % 4;
    if (choice === 0) {
      // Text a few words at a time, spoken to its end.
      for (const piece of 'Hello there, how are you today? I am fine, thanks.'.split(/(?<= )/)) {
        s.ws.send(JSON.stringify({ type: 'text', text: piece }));
        await sleep(30);
      }
      s.ws.send(JSON.stringify({ type: 'flush' }));
      counts.text++;
      if (await waitFor(s, 'speaking')) await waitFor(s, 'idle');
    } else if (choice === 1) {
      // A recording heard to its end.
      await sendAudio(s);
      s.ws.send(JSON.stringify({ type: 'flush' }));
      counts.audio++;
      await waitFor(s, 'heard');
      await waitFor(s, 'idle');
    } else if (choice === 2) {
      // Text interrupted while it is spoken.
      s.ws.send(JSON.stringify({ type: 'text', text: 'This is a long sentence that goes on so that it can be cut off in the middle of it.' }));
      await waitFor(s, 'speaking');
      await sleep(300 + (round % 7) * 50);
      s.ws.send(JSON.stringify({ type: 'interrupt' }));
      counts.interrupts++;
      await waitFor(s, 'interrupted');
      await waitFor(s, 'idle');
    } else {
      // Audio interrupted while it is heard, then a fresh connection.
      await sendAudio(s, 0.8);
      s.ws.send(JSON.stringify({ type: 'interrupt' }));
      counts.interrupts++;
      await waitFor(s, 'interrupted');
      await waitFor(s, 'heard');
      s.messages.length = 0;
      s.closedByUs = true;
      s.ws.close();
      s = await open(session);
      counts.reconnects++;
    }
    s?.messages.splice(0, s.messages.length);
  }
  if (s) {
    s.closedByUs = true;
    s.ws.close();
  }
}

const memory = [];
const started = Date.now();
const sampler = setInterval(() => memory.push({ t: (Date.now() - started) / 1000, mib: residentMiB(server.pid) }), 10000);
try {
  await Promise.all(Array.from({ length: streams }, (_, i) => talker(i)));
} finally {
  clearInterval(sampler);
  await server.stop();
}
const errorCount = Object.values(errors).reduce((a, b) => a + b, 0);
const afterMinute = memory.filter((m) => m.t >= 60);
const first = afterMinute[0]?.mib ?? memory[0]?.mib;
const last = memory.at(-1)?.mib;
console.log(`live soak: ${seconds} s, ${streams} streams: ${counts.text} texts, ${counts.audio} recordings heard, ` +
  `${counts.interrupts} interrupts, ${counts.reconnects} reconnects, ${counts.recorded} utterances recorded, ${counts.frames} frames`);
console.log(`errors: ${errorCount}${errorCount ? ' ' + JSON.stringify(errors) : ''}`);
console.log(`resident memory (MiB) every 10 s: ${memory.map((m) => m.mib.toFixed(0)).join(' ')}`);
if (first && last) console.log(`after the first minute: ${first.toFixed(1)} → ${last.toFixed(1)} MiB (${(((last - first) / first) * 100).toFixed(1)}%)`);
process.exit(errorCount === 0 && (!first || last < first * 1.1) ? 0 : 1);
