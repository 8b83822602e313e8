// What the live benchmarks share: the test recording's samples, and audio chunks as a client
// sends them ("PCM1", float64 t on the audio's clock, uint32 rate, int16 samples; docs/live.md).
import { readFileSync } from 'node:fs';

// tests/data/speech/hello.wav (mono 16-bit): its rate and samples.
export function testRecording() {
  const wav = readFileSync(new URL('../../tests/data/speech/hello.wav', import.meta.url));
  const rate = wav.readUInt32LE(24);
  const dataAt = wav.indexOf('data') + 8;
  const end = wav.length - ((wav.length - dataAt) % 2);
  return { rate, samples: new Int16Array(wav.buffer.slice(wav.byteOffset + dataAt, wav.byteOffset + end)) };
}

export function pcmChunk(samples, t, rate) {
  const chunk = Buffer.alloc(16 + samples.length * 2);
  chunk.write('PCM1', 0);
  chunk.writeDoubleLE(t, 4);
  chunk.writeUInt32LE(rate, 12);
  Buffer.from(samples.buffer, samples.byteOffset, samples.length * 2).copy(chunk, 16);
  return chunk;
}
