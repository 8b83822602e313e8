// The editor by keyboard and for assistive technology, end to end: Space and Enter on focused
// controls, focus outlines, the ARIA slider pattern, timeline keys by keyboard, and WCAG 2.2 AA
// checked by axe-core in each state.
//   node --test tests/e2e/access.test.mjs
import assert from 'node:assert/strict';
import { describe, test } from 'node:test';
import {
  assertAccessible,
  editorSuite,
  near,
  serverGet,
  sessionOf,
  typeNumber,
  until,
} from './support.mjs';

const editor = editorSuite();
const { fresh, finish, parameters } = editor;

describe('the editor by keyboard and assistive technology', () => {
  test('Space on a focused button presses it instead of starting playback; focus shows', async () => {
    const t = await fresh();
    const page = t.page;
    // Keys at 0 and 10 (something to play, looped); the playhead waits at 20.
    await page.locator('#set-key').click();
    await typeNumber(page, '[data-parameter=jawangle]', 15);
    await until(async () => (await parameters(page)).jawangle === 15);
    await page.locator('#set-key').click();
    await until(async () => (await page.locator('#frame-counter').textContent()) === 'frame 20 · after the end (10)');
    await page.locator('#stop').focus();
    await page.keyboard.press('Space'); // Stop, pressed: the playhead goes to the start
    await until(async () => (await page.locator('#frame-counter').textContent()) === 'frame 0 / 10', { what: 'Stop pressed' });
    await page.waitForTimeout(800);
    assert.equal(await page.locator('#frame-counter').textContent(), 'frame 0 / 10', 'nothing plays');
    // The keyboard's place shows, on lil-gui's fields too (they showed no outline).
    await page.locator('[data-parameter=smile] input').focus();
    await page.keyboard.press('Tab');
    await page.keyboard.press('Shift+Tab');
    const outline = await page.evaluate(() => getComputedStyle(document.activeElement).outlineStyle);
    assert.notEqual(outline, 'none', 'a focus outline on the focused field');
    // Upload… and Open… are reached by Tab and open the file chooser with Enter (they were labels
    // over hidden inputs, which take no focus). Playwright intercepts choosers once a listener
    // has turned that on, which it does asynchronously: a chooser opened before is missed.
    page.on('filechooser', () => {});
    await page.waitForTimeout(200);
    for (const id of ['upload-model-button', 'load-animation-button']) {
      await page.locator('#new-session').focus();
      let reached = false;
      for (let i = 0; i < 20 && !reached; i++) {
        await page.keyboard.press('Tab');
        reached = await page.evaluate((wanted) => document.activeElement?.id === wanted, id);
      }
      assert.ok(reached, `${id} is reached by Tab`);
      const [chooser] = await Promise.all([page.waitForEvent('filechooser'), page.keyboard.press('Enter')]);
      assert.ok(chooser, `${id} opens the file chooser`);
      await chooser.setFiles([]); // closed with nothing chosen, as Cancel does
    }
    // With nothing focused, Space still plays and pauses.
    await page.locator('#stop').blur();
    await page.keyboard.press('Space');
    await page.keyboard.press('Space');
    await finish(t);
  });

  test('sliders follow the ARIA slider pattern and timeline keys are selected and moved by keyboard', async () => {
    const t = await fresh();
    const page = t.page;
    // Every slider track is a focusable slider with a name, a value and a range.
    const tracks = await page.locator('.lil-gui .slider').evaluateAll((all) =>
      all.map((el) => ({
        role: el.getAttribute('role'),
        focusable: el.tabIndex === 0,
        named: Boolean(document.getElementById(el.getAttribute('aria-labelledby'))?.textContent.trim()),
        ranged: el.hasAttribute('aria-valuemin') && el.hasAttribute('aria-valuemax') && el.hasAttribute('aria-valuenow'),
      })),
    );
    assert.ok(tracks.length >= 36, `${tracks.length} slider tracks`);
    for (const track of tracks) assert.deepEqual(track, { role: 'slider', focusable: true, named: true, ranged: true });

    // Smile runs −1..1 in steps of 0.01: → a step, Page Up a tenth of the range, End and Home its ends.
    const smile = page.locator('[data-parameter=smile] .slider');
    await smile.focus();
    const smileIs = (v, what) => until(async () => near((await parameters(page)).smile, v, 1e-9), { what });
    await page.keyboard.press('ArrowRight');
    await smileIs(0.01, '→ to step smile to 0.01');
    await page.keyboard.press('PageUp');
    await smileIs(0.21, 'Page Up to add a tenth of the range');
    await page.keyboard.press('End');
    await smileIs(1, 'End to go to the top');
    assert.equal(await smile.getAttribute('aria-valuenow'), '1');
    assert.equal(await page.locator('[data-parameter=smile] input').inputValue(), '1.00');
    await page.keyboard.press('Home');
    await smileIs(-1, 'Home to go to the bottom');
    // The editor's own keys wait: ← on a slider steps the slider, not the playhead.
    await page.keyboard.press('ArrowLeft');
    assert.equal(await page.locator('#frame-counter').textContent(), 'frame 0');
    // Each key press is one undo step.
    await page.locator('#undo').click();
    await smileIs(1, 'undo to take back Home alone');

    // The timeline: keys at 0, 10 and 20 (K sets one and moves on by "frames between keys").
    await page.locator('#viewport').click({ position: { x: 5, y: 5 } });
    for (let i = 0; i < 3; i++) await page.keyboard.press('k');
    const keyFrames = async () => (await serverGet(editor.server.base, await sessionOf(page), '/keyframes')).keyframes.map((k) => k.frame);
    await until(async () => (await keyFrames()).length === 3, { what: 'three keys' });
    const timelineCanvas = page.locator('#timeline');
    await until(async () => (await timelineCanvas.getAttribute('aria-valuetext')).includes('key frames at 0, 10, 20'), {
      what: 'the timeline to show the three keys',
    });
    await timelineCanvas.focus();
    await page.keyboard.press('Home');
    await page.keyboard.press('PageDown'); // the next key after frame 0: 10, selected
    await until(async () => (await timelineCanvas.getAttribute('aria-valuetext')) === 'frame 10; key frames at 0, 10, 20; key 10 selected', {
      what: 'Page Down to select the key at 10',
    });
    await page.keyboard.press('Shift+ArrowRight');
    await until(async () => (await keyFrames()).join() === '0,11,20', { what: 'Shift+→ to move it to 11' });
    await until(async () => (await timelineCanvas.getAttribute('aria-valuetext')).endsWith('key 11 selected'), {
      what: 'the moved key to stay selected',
    });
    await page.keyboard.press('Shift+PageUp'); // ten on: 21 is free
    await until(async () => (await keyFrames()).join() === '0,20,21', { what: 'Shift+Page Up to move it ten frames' });
    await until(async () => (await timelineCanvas.getAttribute('aria-valuetext')).endsWith('key 21 selected'));
    await page.keyboard.press('PageUp'); // the key before 21: 20
    await until(async () => (await timelineCanvas.getAttribute('aria-valuetext')).endsWith('key 20 selected'));
    await page.keyboard.press('Shift+ArrowRight'); // 21 is taken: it stays
    await page.waitForTimeout(300);
    assert.equal((await keyFrames()).join(), '0,20,21');
    await page.keyboard.press('Delete');
    await until(async () => (await keyFrames()).join() === '0,21', { what: 'Delete to delete the selected key' });
    await finish(t);
  });

  test('WCAG 2.2 AA, checked by axe-core: no violations in each panel and state the editor shows', async () => {
    const t = await fresh();
    const page = t.page;
    await assertAccessible(page, 'the editor as it opens at 1280×800');
    // Every folder of the control panel open (Camera, Blend and the rest start closed).
    await page.locator('.lil-gui .title').evaluateAll((titles) =>
      titles.forEach((title) => title.parentElement.classList.contains('closed') && title.click()),
    );
    await assertAccessible(page, 'every control panel open');
    // Keys on the timeline, one selected; the server's render beside the view.
    await page.locator('#viewport').click({ position: { x: 5, y: 5 } });
    await page.keyboard.press('k');
    await page.keyboard.press('k');
    await until(async () => (await serverGet(editor.server.base, await sessionOf(page), '/keyframes')).keyframes.length === 2);
    await page.locator('#timeline').focus();
    await page.keyboard.press('PageDown');
    await page.locator('#server-render').check();
    await until(() => page.locator('#server-image').evaluate((img) => img.complete && img.naturalWidth > 100));
    await assertAccessible(page, 'key frames, a selected key and the server render');
    // A message that needs reading: blending with no weights.
    await page.locator('[data-blend] ~ .controller.function button, .lil-gui button', { hasText: 'Apply blend' }).click();
    await until(() => page.locator('.message').count());
    await assertAccessible(page, 'an error message');
    // The dialogs, each format's fields.
    await page.locator('#save-picture').click();
    await assertAccessible(page, 'the picture dialog');
    await page.locator('#picture-dialog button[value=cancel]').click();
    await page.locator('#export').click();
    for (const format of ['webm', 'gif', 'glb']) {
      await page.locator('#export-format').selectOption(format);
      await assertAccessible(page, `the export dialog for ${format}`);
    }
    await page.keyboard.press('Escape');
    // The other size web/README.md names.
    await page.setViewportSize({ width: 1920, height: 1080 });
    await assertAccessible(page, 'the editor at 1920×1080');
    await finish(t);
  });

});
