#!/usr/bin/env node
// An example client of Mien's live channel (docs/live.md): creates a session (or uses yours),
// sends text a few words at a time as a language model would, prints what comes back, and
// writes the speech it hears to a WAV file. With --audio, it sends a WAV file's audio instead,
// in 20 ms chunks at the pace a microphone would, and the face lip-syncs it as it is heard.
//
//   node docs/live/client.mjs --text "Hello there. How are you?" --wav hello.wav
//   node docs/live/client.mjs --session ID --token=TOKEN --text "…" --interrupt-after 1.5
//   (--token=TOKEN with the "=": a token may begin with "-")
//   node docs/live/client.mjs --audio speech.wav
//
// Node 22 has a WebSocket of its own; on Node 18 and 20 this takes the `ws` package
// (npm install ws, or NODE_PATH=tests/node_modules in a checkout after script/bootstrap).
import { readFileSync, writeFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { parseArgs } from 'node:util';

const { values: options } = parseArgs({
  options: {
    url: { type: 'string', default: 'http://localhost:8080' },
    session: { type: 'string' },
    token: { type: 'string' },
    text: { type: 'string', default: 'Hello there. How are you today?' },
    voice: { type: 'string' },
    wav: { type: 'string' },
    audio: { type: 'string' },
    arkit: { type: 'boolean', default: false },
    record: { type: 'boolean', default: false },
    'interrupt-after': { type: 'string' },
    quiet: { type: 'boolean', default: false },
  },
});

let WebSocketClass = globalThis.WebSocket;
if (!WebSocketClass) {
  try {
    WebSocketClass = createRequire(import.meta.url)('ws');
  } catch {
    console.error('this Node has no WebSocket: use Node 22, or npm install ws');
    process.exit(2);
  }
}

async function createSession() {
  const answer = await fetch(`${options.url}/api/v1/sessions`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: '{}',
  });
  if (answer.status !== 201) throw new Error(`creating a session: ${answer.status} ${await answer.text()}`);
  const { id, token } = await answer.json();
  return { id, token };
}

const session = options.session ? { id: options.session, token: options.token } : await createSession();
const address = `${options.url.replace(/^http/, 'ws')}/api/v1/sessions/${session.id}/live`;
// Browsers cannot set headers on a WebSocket: the token goes as a second subprotocol.
const socket = new WebSocketClass(address, ['mien.live.v1', `bearer.${session.token}`]);
socket.binaryType = 'arraybuffer';

const audio = [];  // Int16Array chunks, in order
let frames = 0, sampleRate = 22050, jawRange = [Infinity, -Infinity];
const say = (...words) => options.quiet || console.log(...words);

socket.onopen = async () => {
  const settings = { type: 'configure', record: options.record };
  if (options.voice) settings.voice = options.voice;
  if (options.arkit) settings.outputs = ['parameters', 'arkit'];
  socket.send(JSON.stringify(settings));
  if (options.audio) {
    await sendAudio(options.audio);
    socket.send(JSON.stringify({ type: 'end' }));
    return;
  }
  // The text in pieces of two words, 30 ms apart, like a language model's tokens.
  const words = options.text.split(/(?<= )/);
  for (let i = 0; i < words.length; i += 2) {
    socket.send(JSON.stringify({ type: 'text', text: words.slice(i, i + 2).join('') }));
    await new Promise((resolve) => setTimeout(resolve, 30));
  }
  if (options['interrupt-after']) {
    setTimeout(() => socket.send(JSON.stringify({ type: 'interrupt' })), Number(options['interrupt-after']) * 1000);
    setTimeout(() => socket.send(JSON.stringify({ type: 'end' })), Number(options['interrupt-after']) * 1000 + 300);
  } else {
    socket.send(JSON.stringify({ type: 'end' }));
  }
};

// A mono 16-bit WAV as a microphone sends it: chunks of 20 ms, each "PCM1", float64 time on the
// audio's clock, uint32 rate, int16 samples (little-endian), at the pace they are recorded.
async function sendAudio(file) {
  const wav = readFileSync(file);
  const format = wav.indexOf('fmt ');
  const data = wav.indexOf('data');
  if (wav.toString('latin1', 0, 4) !== 'RIFF' || format < 0 || data < 0 || wav.readUInt16LE(format + 10) !== 1 ||
      wav.readUInt16LE(format + 22) !== 16) {
    console.error(`${file}: a mono 16-bit WAV, please`);
    process.exit(2);
  }
  const rate = wav.readUInt32LE(format + 12);
  const samples = wav.subarray(data + 8, data + 8 + wav.readUInt32LE(data + 4));
  const step = Math.round(rate / 50) * 2;  // bytes of 20 ms
  const began = Date.now();
  for (let at = 0; at < samples.length; at += step) {
    const header = Buffer.alloc(16);
    header.write('PCM1', 0);
    header.writeDoubleLE(at / 2 / rate, 4);
    header.writeUInt32LE(rate, 12);
    socket.send(Buffer.concat([header, samples.subarray(at, at + step)]));
    const due = began + ((at + step) / 2 / rate) * 1000;
    await new Promise((resolve) => setTimeout(resolve, Math.max(0, due - Date.now())));
  }
}

socket.onmessage = (event) => {
  if (typeof event.data !== 'string') {
    // An audio chunk: "PCM1", float64 time, uint32 rate, int16 samples (little-endian).
    const view = new DataView(event.data);
    sampleRate = view.getUint32(12, true);
    audio.push(new Int16Array(event.data.slice(16)));
    return;
  }
  const message = JSON.parse(event.data);
  switch (message.type) {
    case 'frame': {
      ++frames;
      const jaw = message.parameters?.jawangle;
      if (jaw !== undefined) jawRange = [Math.min(jawRange[0], jaw), Math.max(jawRange[1], jaw)];
      break;
    }
    case 'viseme':
      break;  // one every 50 to 100 ms: too many to print
    case 'word':
      say(`${message.t.toFixed(3)}  word      ${message.text}`);
      break;
    case 'listening':
    case 'heard':
      say(`${message.t.toFixed(3)}  ${message.type.padEnd(9)} ${message.utterance} from ${message.start.toFixed(3)}`);
      break;
    case 'utterance':
      say(`${message.start.toFixed(3)}  utterance ${message.id} "${message.text}" until ${message.end.toFixed(3)}`);
      break;
    case 'error':
      console.error(`${message.t.toFixed(3)}  error     ${message.message}`);
      break;
    default:
      say(`${(message.t ?? 0).toFixed(3)}  ${message.type}`);
  }
};

socket.onclose = (event) => {
  const samples = audio.reduce((n, chunk) => n + chunk.length, 0);
  console.log(`closed ${event.code}: ${frames} frames, ${(samples / sampleRate).toFixed(2)} s of audio, ` +
              `jaw ${jawRange[0].toFixed(1)}..${jawRange[1].toFixed(1)}`);
  if (options.wav) {
    const wav = Buffer.alloc(44 + samples * 2);
    wav.write('RIFF', 0);
    wav.writeUInt32LE(36 + samples * 2, 4);
    wav.write('WAVEfmt ', 8);
    wav.writeUInt32LE(16, 16);
    wav.writeUInt16LE(1, 20);  // PCM
    wav.writeUInt16LE(1, 22);  // mono
    wav.writeUInt32LE(sampleRate, 24);
    wav.writeUInt32LE(sampleRate * 2, 28);
    wav.writeUInt16LE(2, 32);
    wav.writeUInt16LE(16, 34);
    wav.write('data', 36);
    wav.writeUInt32LE(samples * 2, 40);
    let at = 44;
    for (const chunk of audio) for (const v of chunk) at = wav.writeInt16LE(v, at);
    writeFileSync(options.wav, wav);
  }
  process.exit(event.code === 1000 ? 0 : 1);
};
socket.onerror = (event) => {
  console.error(`live channel: ${event.message ?? 'the connection failed'}`);
};
