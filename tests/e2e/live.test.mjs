// The editor's Live mode against a real `mien serve` (docs/live.md): what is typed in Say is
// spoken while it is typed, clause by clause, with the face drawn from the channel's vertices;
// Stop interrupts; the microphone (Chromium's fake device, fed from a WAV file) is lip-synced as
// it is heard, its median sound → viseme delay within the 200 ms target (the benchmark measures
// the tail, docs/performance.md).
//   node --test tests/e2e/live.test.mjs
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { after, before, describe, test } from 'node:test';
import {
  assertAccessible,
  canvasThumb,
  launchBrowser,
  openEditor,
  root,
  shot,
  startServer,
  thumbDifference,
  until,
  viewCanvas,
} from './support.mjs';

let server;
let browser;

before(async () => {
  server = await startServer();
  const speech = join(root, 'tests/data/speech/hello.wav');
  browser = await launchBrowser([
    '--use-fake-device-for-media-stream',
    '--use-fake-ui-for-media-stream',
    `--use-file-for-fake-audio-capture=${speech}`,
  ]);
});
after(async () => {
  await browser?.close();
  await server?.stop();
});

async function fresh() {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, permissions: ['microphone'] });
  const page = await openEditor(context, server.base);
  return { context, page };
}
async function finish({ context, page }) {
  const problems = page.problems;
  await context.close();
  assert.deepEqual(problems, [], 'the page logged errors');
}
const stats = (page) => page.evaluate(() => JSON.parse(JSON.stringify(window.mien.stats.live)));
const jawRange = (s, since = 0) => {
  const jaw = s.jaw.filter(([at]) => at >= since).map(([, j]) => j);
  return jaw.length ? Math.max(...jaw) - Math.min(...jaw) : 0;
};
const percentile = (values, p) => {
  const sorted = [...values].sort((a, b) => a - b);
  return sorted[Math.min(sorted.length - 1, Math.floor((p / 100) * sorted.length))];
};

describe('the Live mode', () => {
  test('text typed in Say is spoken clause by clause as it is typed, the view moving with it; Stop interrupts', async () => {
    const t = await fresh();
    const page = t.page;
    const still = await canvasThumb(page, viewCanvas);
    await page.locator('#live').click();
    await until(async () => (await page.locator('#live').getAttribute('aria-pressed')) === 'true', { what: 'Live on' });
    assert.equal(await page.locator('#live-mic').isVisible(), true);
    // Typed a key at a time: the first clause is spoken before the rest is typed.
    await page.locator('#speech-text').click();
    await page.keyboard.type('Hello there, ', { delay: 40 });
    await until(async () => (await stats(page)).utterances >= 1, { what: 'the first clause spoken', ms: 15000 });
    await page.keyboard.type('this sentence goes on for a while so that there is time to stop it', { delay: 15 });
    await until(async () => jawRange(await stats(page)) > 3, { what: 'the mouth moving in the frames', ms: 15000 });
    const moving = await canvasThumb(page, viewCanvas);
    assert.ok(thumbDifference(still, moving) > 0.5, 'the view did not change with the live frames');
    await shot(page, 'live-typing');
    await assertAccessible(page, 'Live on, speaking what is typed');
    await page.keyboard.press('Enter'); // speaks the rest
    assert.equal(await page.locator('#speech-text').inputValue(), '');
    await until(async () => (await stats(page)).utterances >= 2, { what: 'the rest spoken', ms: 15000 });
    await page.waitForTimeout(400);
    await page.locator('#live-stop').click();
    await until(async () => (await stats(page)).interrupted >= 1, { what: 'interrupted', ms: 5000 });
    const cut = await page.evaluate(() => performance.now());
    await page.waitForTimeout(600);
    const after = await stats(page);
    assert.ok(jawRange(after, cut + 200) < 1e-6, `the mouth still moved after Stop (${jawRange(after, cut + 200)})`);
    // Leaving Live gives the view back to the session.
    await page.locator('#live').click();
    await until(async () => (await page.locator('#live').getAttribute('aria-pressed')) === 'false', { what: 'Live off' });
    assert.equal(await page.locator('#live-mic').isVisible(), false);
    await finish(t);
  });

  test('the microphone is lip-synced as it is heard', async () => {
    const t = await fresh();
    const page = t.page;
    await page.locator('#live').click();
    await until(async () => (await page.locator('#live').getAttribute('aria-pressed')) === 'true', { what: 'Live on' });
    await page.locator('#live-mic').click();
    await until(async () => (await page.locator('#live-mic').getAttribute('aria-pressed')) === 'true', { what: 'the microphone on' });
    const started = await page.evaluate(() => performance.now());
    await until(async () => (await stats(page)).listening >= 1, { what: 'the server listening', ms: 10000 });
    await until(async () => (await stats(page)).visemes >= 15, { what: 'visemes of the voice', ms: 20000 });
    const s = await stats(page);
    assert.ok(jawRange(s, started) > 3, `the mouth hardly moved with the voice (${jawRange(s, started)})`);
    assert.ok(s.delays.length >= 10, `only ${s.delays.length} visemes timed`);
    // Each sound's chunk → the viseme that shows it: by design 0.1 s plus the chunk and the frame
    // tick (docs/live.md). The target is 200 ms; the median must keep it here, and the tail is
    // the benchmark's to measure (docs/performance.md: p95 147 ms), not a test run's on a busy
    // machine. (Measured here 2026-12-23: p50 124 ms, p95 140 ms.)
    const p50 = percentile(s.delays, 50);
    console.log(`live e2e: microphone sound → viseme p50 ${p50.toFixed(0)} ms, p95 ${percentile(s.delays, 95).toFixed(0)} ms (${s.delays.length})`);
    assert.ok(p50 <= 200, `sound → viseme p50 ${p50.toFixed(0)} ms`);
    await shot(page, 'live-microphone');
    // Stop interrupts what is heard; turning the microphone off ends its speech.
    await page.locator('#live-stop').click();
    await until(async () => (await stats(page)).interrupted >= 1, { what: 'interrupted', ms: 5000 });
    await until(async () => (await stats(page)).heard >= 1, { what: 'the cut speech heard', ms: 5000 });
    await page.locator('#live-mic').click();
    assert.equal(await page.locator('#live-mic').getAttribute('aria-pressed'), 'false');
    await finish(t);
  });
});
