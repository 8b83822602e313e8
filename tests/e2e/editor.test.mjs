// The browser editor end to end: Debian's Chromium (headless, via playwright-core) against a
// real `mien serve`. Screenshots of the main states go to test-artifacts/e2e/.
//   node --test tests/e2e/         (needs build/bin/mien, web/node_modules, tests/node_modules)
import assert from 'node:assert/strict';
import { mkdirSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { after, describe, test } from 'node:test';
import {
  artifacts,
  canvasThumb,
  curveCanvas,
  dragSlider,
  editorSuite,
  near,
  openEditor,
  serverGet,
  sessionOf,
  shot,
  thumbDifference,
  typeNumber,
  until,
  viewCanvas,
} from './support.mjs';

const editor = editorSuite();
const { fresh, finish, parameters } = editor;
const scratch = mkdtempSync(join(tmpdir(), 'mien-e2e-files-'));
after(() => rmSync(scratch, { recursive: true, force: true }));
// Chromium logs every fetch answered 4xx as a console error; tests that provoke one on purpose
// (and check the message the page shows) allow exactly that line.
const refused = /^console error: Failed to load resource: the server responded with a status of 422/;

describe('the editor', () => {
  test('loads with no console errors, draws the face, and looks calm at 1280×800 and 1920×1080', async () => {
    const t = await fresh();
    const thumb = await canvasThumb(t.page, viewCanvas);
    const background = thumb[0];
    // 5% of the thumbnail: the head and neck, the skin and shirt lighter than the background.
    assert.ok(thumb.filter((v) => Math.abs(v - background) > 20).length > 115, 'the face is drawn');
    assert.match(await t.page.locator('#session-label').textContent(), /^session [0-9a-f]{8}$/);
    await shot(t.page, 'editor-1280x800');
    // At 1280×800 (web/README.md's smallest size) the toolbar, the transport and the speech row
    // each keep to one line (the toolbar wrapped onto two, the timeline's hint was cut).
    const heightOf = (selector) => t.page.locator(selector).evaluate((e) => e.getBoundingClientRect().height);
    assert.ok((await heightOf('.toolbar')) < 50, `the toolbar is ${await heightOf('.toolbar')}px tall at 1280`);
    assert.ok((await heightOf('.transport')) < 45, `the transport is ${await heightOf('.transport')}px tall`);
    assert.ok((await heightOf('.speech-panel')) < 45, `the speech row is ${await heightOf('.speech-panel')}px tall`);
    const hint = await t.page.locator('.transport .hint').evaluate((e) => e.scrollWidth <= e.clientWidth + 1);
    assert.ok(hint, "the timeline's hint is not cut");
    // Each mode redraws the view and is the session's; the server's own frame shows beside it.
    let last = thumb;
    for (const mode of ['wireframe', 'flat', 'textured', 'smooth']) {
      await t.page.locator('#mode').selectOption(mode);
      await until(async () => (await serverGet(editor.server.base, await sessionOf(t.page), '/scene')).scene.mode === mode);
      if (mode !== 'smooth') {
        await until(async () => thumbDifference(last, await canvasThumb(t.page, viewCanvas)) > 10, {
          what: `the ${mode} view`,
        });
        last = await canvasThumb(t.page, viewCanvas);
        await shot(t.page, `mode-${mode}`);
      }
    }
    await t.page.locator('#server-render').check();
    await until(() => t.page.locator('#server-image').evaluate((img) => img.complete && img.naturalWidth > 100), {
      what: 'the server render',
    });
    await shot(t.page, 'server-render');
    await t.page.locator('#server-render').uncheck();
    await t.page.setViewportSize({ width: 1920, height: 1080 });
    await t.page.waitForTimeout(300);
    await shot(t.page, 'editor-1920x1080');
    // Nothing in the toolbar wraps onto a second line at either size.
    const height = await t.page.locator('.toolbar').evaluate((e) => e.getBoundingClientRect().height);
    assert.ok(height < 50, `toolbar is ${height}px tall`);
    await finish(t);
  });

  test('dragging a slider changes the canvas and the server parameters, as one undo step', async () => {
    const t = await fresh();
    const before = await canvasThumb(t.page, viewCanvas);
    await dragSlider(t.page, '[data-parameter=jawangle]', 0.02, 0.9);
    const jaw = await until(async () => {
      const p = await parameters(t.page);
      return p.jawangle > 15 && p.jawangle;
    }, { what: 'jawangle on the server' });
    await until(async () => thumbDifference(before, await canvasThumb(t.page, viewCanvas)) > 20, {
      what: 'the canvas to change',
    });
    const shown = Number(await t.page.locator('[data-parameter=jawangle] input').inputValue());
    assert.ok(near(shown, jaw, 0.01), `slider ${shown} vs server ${jaw}`);
    await shot(t.page, 'slider-jaw-open');
    await t.page.locator('#undo').click();
    await until(async () => (await parameters(t.page)).jawangle === 0, { what: 'the drag to undo in one step' });
    await finish(t);
  });

  test('each expression button sets its preset; blending applies the weighted mix', async () => {
    const t = await fresh();
    const presets = (await (await fetch(`${editor.server.base}/api/v1/expressions`)).json()).expressions;
    for (const preset of presets) {
      await t.page.locator(`[data-expression="${preset.name}"] button`).click();
      await until(async () => {
        const p = await parameters(t.page);
        return Object.entries(preset.parameters).every(([n, v]) => near(p[n], v));
      }, { what: `the ${preset.name} preset` });
      await until(
        async () =>
          near(Number(await t.page.locator('[data-parameter=smile] input').inputValue()), preset.parameters.smile, 0.01),
        { what: `the smile slider to show ${preset.name}'s` },
      );
    }
    await shot(t.page, `expression-${presets[presets.length - 1].name}`);
    // Blend fear and sad half and half; the server's own blend of the same weights is the truth.
    await t.page.locator('.lil-gui .title', { hasText: 'Blend' }).click();
    await typeNumber(t.page, '[data-blend=fear]', 0.5);
    await typeNumber(t.page, '[data-blend=sad]', 0.5);
    await t.page.locator('.lil-gui button', { hasText: 'Apply blend' }).click();
    const reference = await (
      await fetch(`${editor.server.base}/api/v1/sessions`, {
        method: 'POST',
        body: JSON.stringify({}),
        headers: { 'Content-Type': 'application/json' },
      })
    ).json();
    const blended = await (
      await fetch(`${editor.server.base}/api/v1/sessions/${reference.id}/expression`, {
        method: 'POST',
        body: JSON.stringify({ blend: { fear: 0.5, sad: 0.5 } }),
        headers: { 'Content-Type': 'application/json', Authorization: `Bearer ${reference.token}` },
      })
    ).json();
    await until(async () => {
      const p = await parameters(t.page);
      return Object.entries(blended.parameters).every(([n, v]) => near(p[n], v));
    }, { what: 'the blend' });
    await shot(t.page, 'blend-fear-sad');
    await finish(t);
  });

  test('custom expressions, keys that hold the light, scrubbing, tension, and errors in plain words', async () => {
    const t = await fresh();
    const page = t.page;
    const session = await sessionOf(page);
    // Save the current face as an expression; its button appears and applies it.
    await typeNumber(page, '[data-parameter=browinner]', 0.7);
    await until(async () => (await parameters(page)).browinner === 0.7);
    await page.locator('.lil-gui .controller.string input').fill('worried');
    await page.locator('.lil-gui .controller.string input').press('Enter');
    await page.locator('.lil-gui button', { hasText: 'Save current as expression' }).click();
    const mine = page.locator('[data-expression=worried] button');
    await mine.waitFor();
    await page.locator('[data-expression=neutral] button').click();
    await until(async () => (await parameters(page)).browinner === 0);
    await mine.click();
    await until(async () => (await parameters(page)).browinner === 0.7, { what: 'the saved expression' });
    // A name the server refuses: its reason, shown.
    await page.locator('.lil-gui .controller.string input').fill('no spaces please');
    await page.locator('.lil-gui .controller.string input').press('Enter');
    await page.locator('.lil-gui button', { hasText: 'Save current as expression' }).click();
    await page.locator('.message', { hasText: 'Saving the expression' }).waitFor();
    // Keys at 0 and 10, the second with the light moved.
    await page.locator('#set-key').click();
    await typeNumber(page, '[data-parameter=jawangle]', 20);
    await typeNumber(page, '[data-scene=light-x]', -70);
    await until(async () => (await serverGet(editor.server.base, session, '/scene')).scene.light.position[0] === -70);
    await page.locator('#key-light').check();
    await page.locator('#set-key').click();
    const keys = await until(async () => {
      const k = (await serverGet(editor.server.base, session, '/keyframes')).keyframes;
      return k.length === 2 && k;
    });
    // The playhead waits past the last key for the next one; the counter says so rather than
    // reading "frame 20 / 10" (it read "frame 10 / 0" after the first key).
    await until(async () => (await page.locator('#frame-counter').textContent()) === 'frame 20 · after the end (10)');
    assert.equal(keys[0].light, undefined);
    assert.deepEqual(keys[1].light.position, [-70, 30, 70]);
    // Move the session's light away; the frames keep the keyed one.
    await typeNumber(page, '[data-scene=light-x]', 60);
    await until(async () => (await serverGet(editor.server.base, session, '/scene')).scene.light.position[0] === 60);
    // Click on the ruler at frame 5: the sliders show the in-between, and so does the face.
    const box = await page.locator('#timeline').boundingBox();
    const xOf = (f) => box.x + 16 + (f / 50) * (box.width - 32);
    await page.mouse.click(xOf(5), box.y + 10);
    await until(async () => (await page.locator('#frame-counter').textContent()) === 'frame 5 / 10');
    const atFive = await serverGet(editor.server.base, session, '/parameters?frame=5');
    assert.deepEqual(atFive.light.position, [-70, 30, 70]); // the only light key holds everywhere
    const sampled = atFive.parameters.jawangle;
    assert.ok(sampled > 0 && sampled < 20);
    await until(async () => near(Number(await page.locator('[data-parameter=jawangle] input').inputValue()), sampled, 0.06), {
      what: 'the jaw slider to show the in-between',
    });
    await until(async () => (await page.evaluate(() => window.mien.viewport.light.position.x)) === -70, {
      what: 'the view to be lit by the keyed light',
    });
    // Playing lights every frame by its sampled light too (the view's light moved away first).
    await page.evaluate(() => window.mien.viewport.setLight([0, 0, 100], [1, 1, 1]));
    await page.locator('#play').click();
    await until(async () => (await page.evaluate(() => window.mien.stats.playback.shown)) > 3);
    assert.equal(await page.evaluate(() => window.mien.viewport.light.position.x), -70);
    await page.locator('#pause').click();
    // The tension slider reaches the server (cardinal-hold's default is 0.5).
    await typeNumber(page, '[data-setting=tension]', 0.1);
    await until(async () => (await serverGet(editor.server.base, session, '/animation')).tension === 0.1);
    await shot(page, 'scrubbed-to-frame-5');
    await finish(t, [refused]);
  });

  test('three key frames, then play: the frame counter and the pixels advance', async () => {
    const t = await fresh();
    const page = t.page;
    await page.locator('#set-key').click(); // frame 0: neutral
    await until(async () => (await page.locator('#frame-counter').textContent()) === 'frame 10 · after the end (0)', {
      what: 'the playhead to move on by the frames between keys',
    });
    await typeNumber(page, '[data-parameter=jawangle]', 22);
    await until(async () => (await parameters(page)).jawangle === 22, { what: 'jaw 22' });
    await page.keyboard.press('k'); // frame 10, by keyboard
    await until(async () => (await page.locator('#frame-counter').textContent()).startsWith('frame 20'));
    await typeNumber(page, '[data-parameter=smile]', 1);
    await until(async () => (await parameters(page)).smile === 1, { what: 'smile 1' });
    await page.locator('#set-key').click();
    const keys = await until(async () => {
      const k = (await serverGet(editor.server.base, await sessionOf(page), '/keyframes')).keyframes;
      return k.length === 3 && k;
    }, { what: 'three key frames' });
    assert.deepEqual(keys.map((k) => k.frame), [0, 10, 20]);
    assert.equal(keys[1].parameters.jawangle, 22);
    await shot(page, 'three-keys');
    // On the timeline: drag the middle key from 10 to 15, then double-click the last to jump to it.
    const box = await page.locator('#timeline').boundingBox();
    const length = 50; // the last key (20) plus the frames between keys (10), at least 50
    const xOf = (f) => box.x + 16 + (f / length) * (box.width - 32);
    const keyY = box.y + box.height * 0.62;
    await page.mouse.move(xOf(10), keyY);
    await page.mouse.down();
    for (const f of [11, 12, 13, 14, 15]) await page.mouse.move(xOf(f), keyY);
    await page.mouse.up();
    await until(async () => {
      const k = (await serverGet(editor.server.base, await sessionOf(page), '/keyframes')).keyframes;
      return JSON.stringify(k.map((x) => x.frame)) === '[0,15,20]';
    }, { what: 'the key to move to 15' });
    await page.mouse.dblclick(xOf(20), keyY);
    await until(async () => (await page.locator('#frame-counter').textContent()) === 'frame 20 / 20');
    // Scrub back to the start, then play.
    await page.locator('#stop').click();
    await until(async () => (await page.locator('#frame-counter').textContent()) === 'frame 0 / 20');
    const first = await canvasThumb(page, viewCanvas);
    await page.locator('#play').click();
    const seen = new Set();
    await until(async () => {
      seen.add(await page.locator('#frame-counter').textContent());
      return seen.size >= 4;
    }, { what: 'the counter to advance' });
    await until(async () => thumbDifference(first, await canvasThumb(page, viewCanvas)) > 20, {
      what: 'the pixels to change while playing',
    });
    await shot(page, 'playing');
    await page.locator('#pause').click();
    await finish(t);
  });

  test('idle life: without a key frame the face blinks, glances and drifts when played; a keyed lid wins', async () => {
    const t = await fresh();
    const page = t.page;
    await page.locator('[data-setting=idle] input').check();
    await until(async () => (await serverGet(editor.server.base, await sessionOf(page), '/animation')).idle.enabled, {
      what: 'idle life to be on',
    });
    // Idle life alone runs ten seconds (250 frames at 25 fps), and plays without a key frame.
    await until(async () => (await page.locator('#frame-counter').textContent()) === 'frame 0 / 250');
    const first = await canvasThumb(page, viewCanvas);
    await page.locator('#play').click();
    const gaze = new Set();
    await until(async () => {
      gaze.add(await page.locator('[data-parameter=gazewidth] input').inputValue());
      return gaze.size >= 3;
    }, { ms: 15000, what: 'the eyes to move to a few fixations' });
    await until(async () => thumbDifference(first, await canvasThumb(page, viewCanvas)) > 3, {
      what: 'the view to move',
    });
    await shot(page, 'idle-playing');
    await page.locator('#pause').click();
    // The curves the server samples show the blinks; a key on the eyelid silences them.
    const session = await sessionOf(page);
    const lids = async () => (await serverGet(editor.server.base, session, '/curves?parameters=eyelid')).curves.eyelid;
    assert.ok(Math.min(...(await lids())) < 0.5, 'a blink in ten seconds');
    await page.locator('#stop').click();
    await page.locator('#set-key').click();
    await until(async () => (await serverGet(editor.server.base, session, '/keyframes')).keyframes.length === 1);
    assert.ok((await lids()).every((v) => v === 1), 'the keyed eyelid holds');
    await finish(t);
  });

  test('in the curve panel a key is dragged to another value and frame, and its tangent handle sets its slope; undo takes each back', async () => {
    const t = await fresh();
    const page = t.page;
    const session = await sessionOf(page);
    const auth = { Authorization: `Bearer ${session.token}`, 'Content-Type': 'application/json' };
    const base = `${editor.server.base}/api/v1/sessions/${session.id}`;
    await fetch(`${base}/animation`, { method: 'PATCH', headers: auth, body: '{"interpolation":"cardinal"}' });
    for (const [frame, jaw] of [[0, 0], [10, 10], [20, 0]])
      await fetch(`${base}/keyframes`, { method: 'POST', headers: auth, body: JSON.stringify({ frame, parameters: { jawangle: jaw, smile: 0.2 } }) });
    const keys = async () => (await serverGet(editor.server.base, session, '/keyframes')).keyframes;
    // Jaw open is plotted; its key at 10 is found where the panel draws it.
    const where = (frame, value) =>
      page.evaluate(([f, v]) => {
        const u = window.mien.curves.plot;
        const r = u.over.getBoundingClientRect();
        return { x: r.left + u.valToPos(f, 'x'), y: r.top + u.valToPos(v, 'y') };
      }, [frame, value]);
    await until(async () => (await page.evaluate(() => window.mien.curves.data?.keys?.jawangle?.length)) === 3, { what: 'the three keys plotted' });
    const drag = async (from, to) => {
      await page.mouse.move(from.x, from.y);
      await page.mouse.down();
      for (let i = 1; i <= 8; i++) await page.mouse.move(from.x + ((to.x - from.x) * i) / 8, from.y + ((to.y - from.y) * i) / 8);
      await page.mouse.up();
    };
    // Up: a higher value at the same frame; the key keeps what else it holds.
    const key = await where(10, 10);
    await drag(key, { x: key.x, y: key.y - 30 });
    const raised = await until(async () => {
      const k = (await keys()).find((k) => k.frame === 10);
      return k.parameters.jawangle > 12 && k;
    }, { what: 'the key at 10 to rise' });
    assert.equal(raised.parameters.smile, 0.2);
    await shot(page, 'curve-key-dragged');
    await page.locator('#undo').click();
    await until(async () => (await keys()).find((k) => k.frame === 10).parameters.jawangle === 10, { what: 'undo to lower it again' });
    // The key last touched shows its handles; the right one dragged up sets a rising slope.
    await until(async () => page.evaluate(() => window.mien.curves.activeMarker()?.frame === 10), { what: 'the key active' });
    const ends = await page.evaluate(() => {
      const c = window.mien.curves;
      const r = c.plot.over.getBoundingClientRect();
      return c.handleEnds(c.activeMarker()).map((p) => ({ x: r.left + p.x, y: r.top + p.y }));
    });
    assert.ok(Math.abs(ends[1].y - ends[0].y) < 2, 'a cardinal peak has a flat tangent');
    await drag(ends[1], { x: ends[1].x, y: ends[1].y - 25 });
    const sloped = await until(async () => (await keys()).find((k) => k.frame === 10).tangents?.jawangle > 0 && (await keys()), {
      what: 'the handle to set a slope',
    });
    assert.equal(sloped.find((k) => k.frame === 10).parameters.jawangle, 10, 'the value stays');
    const curve = (await (await fetch(`${base}/curves?parameters=jawangle&from=0&to=20&step=1`, { headers: auth })).json());
    assert.ok(curve.curves.jawangle[11] > 10, 'the curve rises on past the key');
    await until(async () => page.evaluate(() => window.mien.curves.data.tangents.jawangle[1] > 0), { what: 'the panel to show it' });
    await shot(page, 'curve-tangent');
    // Sideways: the key moves to frame 14, its tangent with it.
    const now = await where(10, 10);
    await drag(now, { x: (await where(14, 10)).x, y: now.y });
    await until(async () => (await keys()).map((k) => k.frame).join() === '0,14,20', { what: 'the key moved to 14' });
    assert.ok((await keys())[1].tangents.jawangle > 0);
    await page.locator('#undo').click();
    await until(async () => (await keys()).map((k) => k.frame).join() === '0,10,20', { what: 'undo to move it back' });
    await page.locator('#undo').click();
    await until(async () => !(await keys())[1].tangents, { what: 'undo to take the slope back' });
    // By keyboard: → chooses the next key, ↑ raises it a hundredth of the range, Shift+↑ tilts
    // its tangent as much, Shift+→ moves it a frame.
    const panel = page.locator('#curve-plot');
    await until(
      async () =>
        page.evaluate(() => {
          const d = window.mien.curves.data;
          return d.keys.jawangle.map(([f]) => f).join() === '0,10,20' && d.tangents.jawangle[1] === 0;
        }),
      { what: 'the panel to show the keys as they were' },
    );
    await panel.focus();
    await page.keyboard.press('ArrowLeft'); // from the key at 10 to the one at 0
    await page.keyboard.press('ArrowRight');
    await until(async () => /key at frame 10 of jawangle/.test(await panel.getAttribute('aria-label')), { what: 'the key at 10 chosen' });
    await page.keyboard.press('ArrowUp');
    await until(async () => (await keys())[1].parameters.jawangle === 10.25, { what: '↑ to raise it' });
    await until(async () => /value 10\.250/.test(await panel.getAttribute('aria-label')));
    await page.keyboard.press('Shift+ArrowUp');
    await until(async () => (await keys())[1].tangents?.jawangle === 0.25, { what: 'Shift+↑ to tilt its tangent' });
    await page.keyboard.press('Shift+ArrowRight');
    await until(async () => (await keys()).map((k) => k.frame).join() === '0,11,20', { what: 'Shift+→ to move it a frame' });
    assert.equal(await page.locator('#frame-counter').textContent(), 'frame 0 / 20', 'the arrows stay in the panel');
    await finish(t);
  });

  test('changing the interpolation changes the plotted curve', async () => {
    const t = await fresh();
    const page = t.page;
    const session = await sessionOf(page);
    const put = (path, body) =>
      fetch(`${editor.server.base}/api/v1/sessions/${session.id}${path}`, {
        method: 'PUT',
        body: JSON.stringify(body),
        headers: { 'Content-Type': 'application/json', Authorization: `Bearer ${session.token}` },
      });
    await put('/animation', {
      format: 'mien-animation',
      version: 1,
      interpolation: 'linear',
      keyframes: [
        { frame: 0, parameters: { jawangle: 0 } },
        { frame: 10, parameters: { jawangle: 20 } },
        { frame: 20, parameters: { jawangle: 5 } },
        { frame: 30, parameters: { jawangle: 25 } },
      ],
    });
    // The other client's change arrives by the event stream.
    await until(async () => (await page.locator('#frame-counter').textContent()).includes('/ 30'), {
      what: 'the editor to follow the REST change',
    });
    await page.waitForTimeout(400);
    const linear = await canvasThumb(page, curveCanvas);
    await page.locator('[data-setting=interpolation] select').selectOption('bspline');
    await until(async () => (await serverGet(editor.server.base, session, '/animation')).interpolation === 'bspline');
    await until(async () => thumbDifference(linear, await canvasThumb(page, curveCanvas)) > 5, {
      what: 'the curve to change',
    });
    await shot(page, 'curve-bspline');
    // A per-parameter override plots too.
    await page.locator('[data-setting=override-interpolation] select').selectOption('step');
    await until(async () => (await serverGet(editor.server.base, session, '/animation')).tracks.jawangle?.interpolation === 'step');
    await finish(t);
  });

  test('save and load an animation round-trip; a bad file shows its error', async () => {
    const t = await fresh();
    const page = t.page;
    await page.locator('#set-key').click();
    await typeNumber(page, '[data-parameter=eyebrow]', 0.8);
    await until(async () => (await parameters(page)).eyebrow === 0.8);
    await page.locator('#set-key').click();
    await until(async () => (await serverGet(editor.server.base, await sessionOf(page), '/keyframes')).keyframes.length === 2);
    const [saved] = await Promise.all([page.waitForEvent('download'), page.locator('#save-animation').click()]);
    const file = join(scratch, 'saved.json');
    await saved.saveAs(file);
    const animation = JSON.parse(readFileSync(file, 'utf8'));
    assert.equal(animation.format, 'mien-animation');
    assert.equal(animation.keyframes.length, 2);
    // Change the session (End jumps to the last key; Delete key removes it), then load the file back.
    await page.locator('#timeline').focus();
    await page.keyboard.press('End');
    await page.locator('#delete-key').click();
    await until(async () => (await serverGet(editor.server.base, await sessionOf(page), '/keyframes')).keyframes.length === 1);
    await page.locator('#load-animation').setInputFiles(file);
    await until(async () => {
      const now = await serverGet(editor.server.base, await sessionOf(page), '/animation');
      delete now.revision;
      return JSON.stringify(now) === JSON.stringify(animation);
    }, { what: 'the loaded animation to equal the saved one' });
    // A bad file: its problems in plain words, and nothing changes.
    const bad = join(scratch, 'bad.json');
    writeFileSync(bad, JSON.stringify({ ...animation, fps: 500, keyframes: [{ frame: -1 }] }));
    await page.locator('#load-animation').setInputFiles(bad);
    const box = page.locator('.message', { hasText: 'bad.json was not loaded' });
    await box.waitFor();
    const text = await box.textContent();
    assert.match(text, /fps: value 500 is outside its range 1\.\.120/);
    assert.match(text, /keyframes\/0\/frame: value -1 is outside its range 0\.\.1000000/);
    await shot(page, 'bad-animation-file');
    const now = await serverGet(editor.server.base, await sessionOf(page), '/animation');
    assert.equal(now.fps, animation.fps);
    await finish(t, [refused]);
  });

  test('the picture dialog saves every format at its size; the export dialog takes size, fps, range and quality, shows progress and downloads a valid GIF', async () => {
    const t = await fresh();
    const page = t.page;
    // The picture dialog: PNG first (the lossless one), then JPEG, WebP, BMP, each at the size asked.
    await page.locator('#save-picture').click();
    assert.deepEqual(await page.locator('#picture-format option').evaluateAll((os) => os.map((o) => o.value)), ['png', 'jpg', 'webp', 'bmp']);
    await page.locator('#picture-dialog button[value=cancel]').click();
    const magic = { png: '\x89PNG', jpg: '\xff\xd8\xff', webp: 'RIFF', bmp: 'BM' };
    for (const [format, start] of Object.entries(magic)) {
      await page.locator('#save-picture').click();
      await page.locator('#picture-format').selectOption(format);
      await page.locator('#picture-width').fill('320');
      await page.locator('#picture-height').fill('200');
      const [picture] = await Promise.all([page.waitForEvent('download'), page.locator('#picture-save').click()]);
      assert.equal(picture.suggestedFilename(), `mien-frame-0.${format}`);
      const bytes = readFileSync(await picture.path());
      assert.equal(bytes.subarray(0, start.length).toString('latin1'), start, format);
      if (format === 'bmp') {
        assert.equal(bytes.readUInt32LE(2), bytes.length); // the header's file size
        assert.equal(bytes.readInt32LE(18), 320);
        assert.equal(Math.abs(bytes.readInt32LE(22)), 200);
      }
    }
    // Escape closes a dialog without doing anything.
    await page.locator('#save-picture').click();
    await page.keyboard.press('Escape');
    assert.equal(await page.locator('#picture-dialog').evaluate((d) => d.open), false);

    await page.locator('#set-key').click();
    await typeNumber(page, '[data-parameter=yangle]', 30);
    await until(async () => (await parameters(page)).yangle === 30);
    await page.keyboard.press('k');
    await until(async () => (await serverGet(editor.server.base, await sessionOf(page), '/keyframes')).keyframes.length === 2);
    // Record what the progress bar shows while the export runs.
    await page.evaluate(() => {
      window.progressSeen = [];
      const bar = document.getElementById('export-progress');
      window.progressTimer = setInterval(() => {
        if (!bar.hidden) window.progressSeen.push(bar.value);
      }, 20);
    });
    await page.locator('#export').click();
    assert.deepEqual(await page.locator('#export-format option').evaluateAll((os) => os.map((o) => o.value)), [
      'webm',
      'gif',
      'png-frames',
      'glb',
    ]);
    await page.locator('#export-format').selectOption('gif');
    assert.equal(await page.locator('#export-width').inputValue(), '256', "the GIF's proposed size");
    assert.ok(await page.locator('#export-dialog fieldset.video').evaluate((f) => f.disabled), 'no video quality for a GIF');
    await page.locator('#export-width').fill('200');
    await page.locator('#export-height').fill('160');
    await page.locator('#export-fps').fill('5');
    await page.locator('#export-from').fill('0');
    await page.locator('#export-to').fill('10');
    const [gif] = await Promise.all([
      page.waitForEvent('download', { timeout: 60000 }),
      page.locator('#export-start').click(),
    ]);
    const bytes = readFileSync(await gif.path());
    assert.equal(bytes.subarray(0, 6).toString('latin1'), 'GIF89a');
    assert.equal(bytes.readUInt16LE(6), 200);
    assert.equal(bytes.readUInt16LE(8), 160);
    // Frames 0..10 at 5 fps of the animation's 25: 3 frames (0, 5, 10), each a graphic control extension.
    let frames = 0;
    for (let i = bytes.indexOf(Buffer.from([0x21, 0xf9, 0x04])); i >= 0; i = bytes.indexOf(Buffer.from([0x21, 0xf9, 0x04]), i + 3)) frames++;
    assert.equal(frames, 3);
    assert.equal(bytes[bytes.length - 1], 0x3b); // the trailer
    const seen = await page.evaluate(() => window.progressSeen);
    assert.ok(seen.length > 0, 'the progress bar was shown');
    assert.ok(Math.max(...seen) > 0, 'the progress bar moved');
    await shot(page, 'export-done');
    await finish(t);
  });

  test('the light and the material: position, colour, ambient, diffuse, specular, shininess', async () => {
    const t = await fresh();
    const page = t.page;
    const scene = async () => (await serverGet(editor.server.base, await sessionOf(page), '/scene')).scene;
    let last = await canvasThumb(page, viewCanvas);
    const changed = async (what) => {
      await until(async () => thumbDifference(last, await canvasThumb(page, viewCanvas)) > 10, { what });
      last = await canvasThumb(page, viewCanvas);
    };
    await typeNumber(page, '[data-scene=light-x]', -80);
    await until(async () => (await scene()).light.position[0] === -80, { what: 'light x on the server' });
    await changed('the light to move in the view');
    await page.locator('[data-scene=light-color] input[type=text]').fill('#ff8040');
    await page.locator('[data-scene=light-color] input[type=text]').press('Enter');
    await until(async () => {
      const c = (await scene()).light.color;
      return near(c[0], 1, 0.01) && near(c[1], 0x80 / 255, 0.01) && near(c[2], 0x40 / 255, 0.01);
    }, { what: 'the light colour on the server' });
    await changed('the light colour in the view');
    await typeNumber(page, '[data-scene=light-ambient]', 0.9);
    await until(async () => near((await scene()).light.ambient, 0.9));
    await changed('the ambient light in the view');
    await page.locator('[data-scene=material-diffuse] input[type=text]').fill('#6080ff');
    await page.locator('[data-scene=material-diffuse] input[type=text]').press('Enter');
    await until(async () => near((await scene()).material.diffuse[2], 1, 0.01), { what: 'the diffuse colour' });
    await changed('the diffuse colour in the view');
    await page.locator('[data-scene=material-specular] input[type=text]').fill('#ffffff');
    await page.locator('[data-scene=material-specular] input[type=text]').press('Enter');
    await typeNumber(page, '[data-scene=material-shininess]', 4);
    await until(async () => {
      const m = (await scene()).material;
      return m.shininess === 4 && near(m.specular[0], 1, 0.01);
    }, { what: 'specular and shininess' });
    await shot(page, 'light-and-material');
    await finish(t);
  });

  test('undo and redo with the buttons and Ctrl+Z / Ctrl+Shift+Z', async () => {
    const t = await fresh();
    const page = t.page;
    await page.locator('[data-expression=happy] button').click();
    await until(async () => (await parameters(page)).smile > 0.5);
    await page.locator('[data-expression=sad] button').click();
    await until(async () => (await parameters(page)).smile < 0);
    await page.locator('#viewport').click(); // focus away from any field
    await page.keyboard.press('Control+z');
    await until(async () => (await parameters(page)).smile > 0.5, { what: 'Ctrl+Z back to happy' });
    await page.keyboard.press('Control+Shift+z');
    await until(async () => (await parameters(page)).smile < 0, { what: 'Ctrl+Shift+Z forward to sad' });
    await page.locator('#undo').click();
    await until(async () => (await parameters(page)).smile > 0.5);
    await until(async () => Number(await page.locator('[data-parameter=smile] input').inputValue()) > 0.5, {
      what: 'the slider to show the undone value',
    });
    await page.locator('#redo').click();
    await until(async () => (await parameters(page)).smile < 0);
    await finish(t);
  });

  // Speed is measured here and recorded in docs/performance.md, not asserted (a loaded CI machine
  // must not turn it red); what is asserted is that the measurements are complete.
  test('measures slider edit → redrawn face latency and dropped frames over 300 frames at 30 fps', async () => {
    const t = await fresh();
    const page = t.page;
    const slider = await page.locator('[data-parameter=jawangle] .slider').boundingBox();
    const y = slider.y + slider.height / 2;
    await page.mouse.move(slider.x + 2, y);
    await page.mouse.down();
    for (let i = 1; i <= 60; i++) {
      await page.mouse.move(slider.x + 2 + ((slider.width - 4) * (i % 30)) / 30, y);
      await page.waitForTimeout(40); // a hand moving the slider: an input event every 40 ms
    }
    await page.mouse.up();
    await page.waitForTimeout(500);
    const latencies = await page.evaluate(() => window.mien.stats.editLatencies);
    assert.ok(latencies.length >= 10, `${latencies.length} edits measured`);
    const sorted = [...latencies].sort((a, b) => a - b);
    const at = (q) => sorted[Math.min(sorted.length - 1, Math.floor(q * sorted.length))];

    const session = await sessionOf(page);
    await fetch(`${editor.server.base}/api/v1/sessions/${session.id}/animation`, {
      method: 'PUT',
      headers: { 'Content-Type': 'application/json', Authorization: `Bearer ${session.token}` },
      body: JSON.stringify({
        format: 'mien-animation',
        version: 1,
        fps: 30,
        interpolation: 'cardinal',
        keyframes: [
          { frame: 0, parameters: { jawangle: 0, yangle: -30 } },
          { frame: 150, parameters: { jawangle: 20, yangle: 30 } },
          { frame: 299, parameters: { jawangle: 0, yangle: -30 } },
        ],
      }),
    });
    await until(async () => (await page.locator('#frame-counter').textContent()).includes('/ 299'));
    await page.locator('#loop').uncheck();
    await page.locator('#stop').click();
    await page.locator('#play').click();
    await until(async () => (await page.locator('#frame-counter').textContent()) === 'frame 299 / 299', {
      ms: 60000,
      what: 'the 300 frames to play',
    });
    const playback = await page.evaluate(() => window.mien.stats.playback);
    assert.equal(playback.shown + playback.dropped, 300, JSON.stringify(playback));
    const measured = {
      slider_edit_to_redraw_ms: { edits: latencies.length, p50: at(0.5), p95: at(0.95), max: sorted.at(-1) },
      playback_300_frames_at_30fps: playback,
    };
    mkdirSync(artifacts, { recursive: true });
    writeFileSync(join(artifacts, 'measurements.json'), JSON.stringify(measured, null, 2) + '\n');
    console.log(`editor measurements: ${JSON.stringify(measured)}`);
    await finish(t);
  });

  test('two pages on one session see each other’s edits; reopening resumes; new session starts fresh', async () => {
    const t = await fresh();
    const second = await openEditor(t.context, editor.server.base); // same storage: the same session
    assert.deepEqual(await sessionOf(second), await sessionOf(t.page));
    await t.page.locator('[data-expression=surprise] button').click();
    await until(async () => Number(await second.locator('[data-parameter=jawangle] input').inputValue()) > 5, {
      what: 'the second page to follow the first',
    });
    await typeNumber(second, '[data-parameter=eyebrow]', -0.5);
    await until(async () => Number(await t.page.locator('[data-parameter=eyebrow] input').inputValue()) === -0.5, {
      what: 'the first page to follow the second',
    });
    await shot(second, 'second-page-in-sync');
    const id = (await sessionOf(t.page)).id;
    await t.page.reload();
    await t.page.waitForSelector('body[data-ready=true]');
    assert.equal((await sessionOf(t.page)).id, id, 'reopening resumes the session');
    assert.equal(Number(await t.page.locator('[data-parameter=eyebrow] input').inputValue()), -0.5);
    await t.page.locator('#new-session').click();
    await until(async () => (await sessionOf(t.page)).id !== id, { what: 'a new session' });
    await until(async () => Number(await t.page.locator('[data-parameter=eyebrow] input').inputValue()) === 0);
    const problems = second.problems;
    await second.close();
    assert.deepEqual(problems, []);
    await finish(t);
  });
});
