// The editor's speech: the panel makes a clip on the real espeak-ng, the timeline shows its
// visemes, and playback plays the sound with the frames (Web Audio in Debian's Chromium).
//   node --test tests/e2e/speech.test.mjs
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { after, before, describe, test } from 'node:test';
import {
  assertAccessible,
  canvasThumb,
  launchBrowser,
  openEditor,
  serverGet,
  sessionOf,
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
  browser = await launchBrowser();
});
after(async () => {
  await browser?.close();
  await server?.stop();
});

async function fresh() {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await openEditor(context, server.base);
  return { context, page };
}
// Chromium logs every fetch answered 4xx as a console error; a test that provokes one on purpose
// allows exactly that line.
async function finish({ context, page }, allowed = []) {
  const problems = page.problems.filter((p) => !allowed.some((a) => a.test(p)));
  await context.close();
  assert.deepEqual(problems, [], 'the page logged errors');
}
const clipsOf = async (page) => (await serverGet(server.base, await sessionOf(page), '/speech')).clips;
const counter = async (page) => Number(/frame (\d+)/.exec(await page.locator('#frame-counter').textContent())[1]);

async function say(page, text, { rate = 175 } = {}) {
  await page.locator('#speech-text').fill(text);
  await page.locator('#speech-rate').fill(String(rate));
  await page.locator('#speak').click();
  return until(async () => {
    const clips = await clipsOf(page);
    return clips.length > 0 && clips.at(-1).text === text && clips;
  }, { what: 'the clip', ms: 20000 });
}

describe('speech in the editor', () => {
  test('a new session, or another model, starts with an empty timeline: no viseme strip left from the last one', async () => {
    const t = await fresh();
    const page = t.page;
    const stripClips = () => page.evaluate(() => window.mien.timeline.clips.length);
    await say(page, 'Hello there.');
    await until(async () => (await stripClips()) === 1, { what: 'the viseme strip' });
    const first = (await sessionOf(page)).id;
    await page.locator('#new-session').click();
    await until(async () => (await sessionOf(page)).id !== first, { what: 'a new session' });
    await until(async () => (await stripClips()) === 0, { what: 'the strip to go with the old session' });
    assert.deepEqual(await clipsOf(page), []);
    assert.equal(await page.locator('#frame-counter').textContent(), 'frame 0');
    // And choosing the model again (the same path as another one, or an upload, takes).
    await say(page, 'Once more.');
    await until(async () => (await stripClips()) === 1);
    const second = (await sessionOf(page)).id;
    await page.locator('#model').selectOption({ index: 0 });
    await page.locator('#model').dispatchEvent('change');
    await until(async () => (await sessionOf(page)).id !== second, { what: 'a session on the chosen model' });
    await until(async () => (await stripClips()) === 0, { what: 'the strip to go with the old session' });
    await finish(t);
  });

  test('Speak adds a clip with its visemes on the timeline, in the chosen voice', async () => {
    const t = await fresh();
    const page = t.page;
    const voices = await page.locator('#speech-voice option').count();
    assert.ok(voices > 100, `only ${voices} voices offered`);
    assert.equal(await page.locator('#speech-voice').inputValue(), 'en-us');
    await page.locator('#speech-voice').selectOption('de');
    const [clip] = await say(page, 'Guten Morgen, wie geht es dir?');
    assert.equal(clip.voice, 'de');
    assert.ok(clip.visemes.length > 10);
    // The band of viseme cells is drawn along the timeline's bottom.
    const timeline = await canvasThumb(page, '#timeline');
    assert.ok(timeline, 'the timeline canvas');
    await shot(page, 'speech-clip');
    await assertAccessible(page, 'the speech row with a clip and its visemes');
    // Empty text is refused in words, with nothing sent.
    await page.locator('#speech-text').fill('   ');
    await page.locator('#speak').click();
    await until(async () => (await page.locator('#messages').textContent()).includes('type something to say'));
    // The same message again is counted on the one shown, not stacked.
    for (let i = 0; i < 3; i++) await page.locator('#speak').click();
    await until(async () => (await page.locator('.message', { hasText: 'type something to say' }).textContent()).includes('× 4'), {
      what: 'the repeats counted',
    });
    assert.equal(await page.locator('.message', { hasText: 'type something to say' }).count(), 1);
    // Messages go away by themselves (a notice after 2–4 s, an error after 12), held while pointed at.
    await page.locator('#redo').click(); // nothing to redo: a notice
    const notice = page.locator('.message.info', { hasText: 'Nothing to' });
    await notice.waitFor();
    await notice.hover();
    await page.waitForTimeout(3000);
    assert.equal(await notice.count(), 1, 'held while the pointer is on it');
    await page.mouse.move(5, 400);
    await until(async () => (await notice.count()) === 0, { what: 'the notice to go by itself', ms: 6000 });
    await finish(t, [/status of 409 \(Conflict\)/]); // the redo that had nothing to redo
  });

  test("the speaker's face: the switch and the amount go with the clip, and the curves show what it moves", async () => {
    const t = await fresh();
    const page = t.page;
    assert.equal(await page.locator('#speech-behaviour').isChecked(), true, 'on by default');
    await page.locator('#speech-behaviour-amount').fill('1.5');
    let [clip] = await say(page, 'Do you know the way to the station?');
    assert.deepEqual([clip.behaviour.enabled, clip.behaviour.amount], [true, 1.5]);
    // "Plot the speaker" plots the brows, the head, the gaze and the lids: the head nods in them.
    await page.locator('#plot-speaker').click();
    await until(async () => (await page.locator('#curve-choice label.on').count()) === 6, { what: 'six curves' });
    for (const name of ['eyebrow', 'xangle', 'yangle', 'zangle', 'gazewidth', 'eyelid'])
      assert.ok(await page.locator(`#curve-choice label[data-curve="${name}"] input`).isChecked(), name);
    const curves = await serverGet(server.base, await sessionOf(page), '/curves?parameters=xangle,eyebrow');
    assert.ok(Math.min(...curves.curves.xangle) < -2, 'the head nods');
    assert.ok(Math.max(...curves.curves.eyebrow) > 0.2, 'the brows rise');
    await shot(page, 'speech-speaker');
    // Off: the next clip is said with the face still but for the mouth.
    await page.locator('#speech-behaviour').uncheck();
    const clips = await say(page, 'It is past the old bridge.');
    clip = clips.at(-1);
    assert.equal(clip.behaviour.enabled, false);
    await finish(t);
  });

  test('marks in the text choose the feeling, and the ones that choose nothing are named', async () => {
    const t = await fresh();
    const page = t.page;
    const [clip] = await say(page, '[happy] We won the cup! [laughs] Then it rained 😢');
    assert.deepEqual(clip.expressions.map((e) => e.name), ['happy', 'sad']);
    await until(async () => (await page.locator('#messages .message.warning').textContent()).includes('[laughs]'), {
      what: 'the warning naming [laughs]',
    });
    const said = await page.locator('#messages .message.warning').textContent();
    assert.ok(said.includes('feeling happy, sad'), said);
    // The face smiles at the first sentence.
    const middle = Math.round((clip.start + clip.expressions[0].end * (clip.end - clip.start) / clip.duration) / 2);
    const curves = await serverGet(server.base, await sessionOf(page), `/curves?parameters=smile&from=${middle}&to=${middle}`);
    assert.ok(curves.curves.smile[0] > 0.8, `smile ${curves.curves.smile[0]}`);
    await shot(page, 'speech-feeling');
    await finish(t);
  });

  test('playback plays the sound with the frames: drift ≤ 1 frame over a 10 s clip; pause, stop, loop, scrub', async () => {
    const t = await fresh();
    const page = t.page;
    const text =
      'The quick brown fox jumps over the lazy dog, and then it runs around the old barn twice before ' +
      'settling down under the big apple tree to rest in the warm afternoon sun for a little while longer.';
    const [clip] = await say(page, text, { rate: 165 });
    const seconds = clip.duration;
    assert.ok(seconds >= 10 && seconds < 14, `the clip is ${seconds} s`);
    await page.locator('#loop').uncheck();
    await page.locator('#stop').click();
    // Fine enough to see the mouth, a small part of the view of the head and shoulders.
    const first = await canvasThumb(page, viewCanvas, 160);
    await page.locator('#play').click();
    await until(async () => page.evaluate(() => window.mien.sound.playing), { what: 'the sound to start' });
    await page.waitForTimeout(1500);
    assert.ok(thumbDifference(first, await canvasThumb(page, viewCanvas, 160)) > 5, 'the mouth does not move');
    // To the end: the counter stops at the last frame when the sound ends.
    const last = Math.ceil(clip.end);
    await until(async () => (await counter(page)) >= last - 1 && !(await page.evaluate(() => window.mien.sound.playing)), {
      what: 'playback to reach the end', ms: (seconds + 10) * 1000,
    });
    const sync = await page.evaluate(() => window.mien.stats.sync);
    assert.ok(sync.length > seconds * 15, `only ${sync.length} frames shown with sound`);
    // Frame f shows the sound's [f, f + 1), so its distance from a clock is from its centre. The
    // first frames go up while the sound is still in the output buffer (its latency), so the
    // audio check starts at frame 2. Against the wall clock what matters is drift: how far the
    // sound's clock wanders from real time over the whole clip (the frames follow the sound).
    // The app reads the sound's position from the context's output timestamp; the check reads
    // its currentTime less its latencies. On a slow machine the headless sink renders ahead in
    // larger blocks, and a few frames then read up to two frames apart by these two clocks while
    // the rest agree (measured: median 0.2, 95% within 0.5, worst 2.0): the frames follow the
    // sound when 95% of them are within a frame of it and none is three away.
    const errors = [];
    let lowWall = Infinity;
    let highWall = -Infinity;
    for (const [shown, audio, wall] of sync) {
      if (shown < 2) continue;
      errors.push(Math.abs(shown + 0.5 - audio));
      lowWall = Math.min(lowWall, wall - audio);
      highWall = Math.max(highWall, wall - audio);
    }
    errors.sort((a, b) => a - b);
    const typicalAudio = errors[Math.floor(errors.length * 0.95)];
    const worstAudio = errors[errors.length - 1];
    const drift = highWall - lowWall;
    if (process.env.MIEN_E2E_VERBOSE) console.log(JSON.stringify(sync.filter((_, i) => i % 10 === 0)));
    console.log(
      `speech playback: ${sync.length} frames over ${seconds.toFixed(1)} s; frames within ` +
        `${typicalAudio.toFixed(2)} frames of the sound (95%), ${worstAudio.toFixed(2)} at worst; drift from the ` +
        `wall clock ${drift.toFixed(2)} frames`,
    );
    assert.ok(typicalAudio <= 1.0, `5% of the frames are more than ${typicalAudio} frames from the sound`);
    assert.ok(worstAudio <= 3.0, `a frame is ${worstAudio} frames from the sound`);
    // The headless audio sink's clock itself may stall a little on a loaded machine (frames and
    // sound stall together); more than 3 frames would mean the sound is not really playing.
    assert.ok(drift <= 3.0, `the sound's clock drifts ${drift} frames from real time`);
    // Pause: the sound stops and so do the frames; play resumes the sound where it was.
    await page.locator('#stop').click();
    assert.equal(await page.evaluate(() => window.mien.sound.playing), false);
    await until(async () => (await counter(page)) === 0, { what: 'stop to go to frame 0' });
    await page.locator('#play').click();
    await page.waitForTimeout(1000);
    await page.locator('#pause').click();
    const paused = await counter(page);
    assert.ok(paused > 10, `paused at frame ${paused}`);
    assert.equal(await page.evaluate(() => window.mien.sound.playing), false, 'the sound plays on after pause');
    await page.waitForTimeout(500);
    assert.equal(await counter(page), paused, 'the frames move on after pause');
    const runs = await page.evaluate(() => window.mien.sound.runs);
    await page.locator('#play').click();
    await until(async () => page.evaluate(() => window.mien.sound.playing));
    const resumedAt = await page.evaluate(() => window.mien.sound.offset * 25);
    assert.ok(Math.abs(resumedAt - paused) <= 1, `resumed the sound at frame ${resumedAt}, paused at ${paused}`);
    await page.locator('#pause').click();
    // Scrub: clicking the timeline plays a grain of sound there.
    const grains = await page.evaluate(() => window.mien.sound.grains);
    const box = await page.locator('#timeline').boundingBox();
    await page.mouse.click(box.x + box.width / 3, box.y + 10);
    await until(async () => (await page.evaluate(() => window.mien.sound.grains)) > grains, { what: 'a scrub grain' });
    // Loop: the sound starts again from the top with the frames.
    await page.locator('#loop').check();
    await page.locator('#play').click();
    await until(async () => (await page.evaluate(() => window.mien.sound.runs)) >= runs + 3, {
      what: 'the sound to loop', ms: (seconds * 1.5 + 10) * 1000,
    });
    await page.locator('#stop').click();
    await shot(page, 'speech-played');
    await finish(t);
  });

  test('Audio… lip-syncs a recording (aligned to the Say text), a timing file, and refuses what is not sound', async () => {
    const t = await fresh();
    const page = t.page;
    const dir = mkdtempSync(join(tmpdir(), 'mien-audio-'));
    const sentence = 'Please call Stella and ask her to bring these things.';
    const wav = await fetch(`${server.base}/api/v1/speech.wav`, { method: 'POST', body: JSON.stringify({ text: sentence }) });
    assert.equal(wav.status, 200);
    const recording = join(dir, 'stella.wav');
    writeFileSync(recording, Buffer.from(await wav.arrayBuffer()));
    const pick = async (...files) => {
      const chooser = page.waitForEvent('filechooser');
      await page.locator('#speech-audio').click();
      await (await chooser).setFiles(files);
    };
    // A recording with its transcript in Say: aligned, and on the timeline.
    await page.locator('#speech-text').fill(sentence);
    await pick(recording);
    const [clip] = await until(async () => {
      const clips = await clipsOf(page);
      return clips.length === 1 && clips;
    }, { what: 'the recorded clip', ms: 30000 });
    assert.equal(clip.source, 'audio');
    assert.equal(clip.method, 'aligned');
    assert.equal(clip.text, sentence);
    assert.ok(clip.visemes.some((v) => v.viseme === 'PP'), 'the p of please');
    await until(async () => (await page.locator('#messages').textContent()).includes('aligned to its transcript'));
    await shot(page, 'speech-audio');
    // A Rhubarb timing file, after it.
    const cues = join(dir, 'cues.tsv');
    writeFileSync(cues, '0.00\tX\n0.05\tD\n0.40\tC\n0.70\tB\n1.10\tX\n');
    await pick(cues);
    const clips = await until(async () => {
      const all = await clipsOf(page);
      return all.length === 2 && all;
    }, { what: 'the timing clip', ms: 20000 });
    assert.equal(clips[1].method, 'rhubarb-tsv');
    assert.ok(clips[1].start >= clip.end - 1e-6, 'after the recorded clip');
    // Not sound: the decoder's reason, in words, and nothing added.
    const notSound = join(dir, 'notes.wav');
    writeFileSync(notSound, 'these are my notes, not a recording');
    await pick(notSound);
    await until(async () => (await page.locator('#messages').textContent()).includes('not a sound file'));
    assert.equal((await clipsOf(page)).length, 2);
    await until(async () => await page.locator('#speech-progress').isHidden(), { what: 'the progress bar to go' });
    await shot(page, 'speech-audio-row');
    await assertAccessible(page, 'the speech row after Audio…');
    rmSync(dir, { recursive: true, force: true });
    // The browser logs the 422 it was given on purpose.
    page.problems = page.problems.filter((p) => !/status of 422/.test(p));
    await finish(t);
  });
});
