// The editor's view and its camera end to end (Debian's Chromium against a real `mien serve`):
// the WebGL view lit and framed as the server's frames are, the framing menu, and the orbit,
// wheel, Camera sliders and Front view moving the session's camera.
//   node --test tests/e2e/view.test.mjs
import assert from 'node:assert/strict';
import { describe, test } from 'node:test';
import {
  canvasThumb,
  editorSuite,
  near,
  serverGet,
  sessionOf,
  shot,
  thumbDifference,
  typeNumber,
  until,
  viewCanvas,
} from './support.mjs';

const editor = editorSuite();
const { fresh, finish } = editor;

describe('the view and its camera', () => {
  test('the WebGL view and the server frame beside it agree in tone, highlights and shadows', async () => {
    // The editor lights as the server does (its direct light is the server's formula, the baked
    // occlusion multiplies both): over the head's pixels, their mean, brightest twentieth and
    // darkest tenth agree. (three.js's own normalised highlight made the view's highlights
    // about four times the server's.)
    const t = await fresh();
    await t.page.locator('#server-render').check();
    const tone = (thumb) => {
      const background = thumb[0];
      const head = thumb.filter((v) => Math.abs(v - background) > 25).sort((a, b) => a - b);
      const at = (q) => head[Math.floor(q * (head.length - 1))];
      return { pixels: head.length, mean: head.reduce((a, b) => a + b, 0) / head.length, low: at(0.1), high: at(0.95) };
    };
    for (const mode of ['smooth', 'textured']) {
      await t.page.locator('#mode').selectOption(mode);
      await until(async () => (await serverGet(editor.server.base, await sessionOf(t.page), '/scene')).scene.mode === mode);
      await t.page.waitForTimeout(300);
      await until(() => t.page.locator('#server-image').evaluate((img) => img.complete && img.naturalWidth > 100), {
        what: 'the server render',
      });
      await t.page.waitForTimeout(500);
      const view = tone(await canvasThumb(t.page, viewCanvas, 96));
      const frame = tone(await canvasThumb(t.page, '#server-image', 96));
      const message = `${mode}: view ${JSON.stringify(view)}, server ${JSON.stringify(frame)}`;
      assert.ok(view.pixels > 300 && frame.pixels > 300, message);
      // Measured: within 1% of each other; three.js's own lighting was 5% brighter on average and
      // 6.6% in the brightest twentieth.
      assert.ok(Math.abs(view.mean - frame.mean) < 0.03 * frame.mean, message);
      assert.ok(Math.abs(view.high - frame.high) < 0.035 * frame.high, message);
      assert.ok(Math.abs(view.low - frame.low) < 0.15 * frame.low + 4, message);
    }
    await finish(t);
  });

  test('the framing menu closes in on the face, on the server too; the wheel zooms; a reload keeps it', async () => {
    const t = await fresh();
    const page = t.page;
    const covered = (thumb) => thumb.filter((v) => Math.abs(v - thumb[0]) > 20).length;
    // The view once it has stopped changing (the session's scene applied, every wheel event taken).
    const settled = async (what) => {
      let last = await canvasThumb(page, viewCanvas);
      await until(async () => {
        await page.waitForTimeout(100);
        const now = await canvasThumb(page, viewCanvas);
        const still = thumbDifference(last, now) < 1;
        last = now;
        return still;
      }, { what });
      return last;
    };
    const bust = await settled('the first view to settle');
    await page.locator('#framing').selectOption('face');
    await until(async () => (await serverGet(editor.server.base, await sessionOf(page), '/scene')).scene.camera.framing === 'face', {
      what: 'the framing on the server',
    });
    await until(async () => covered(await canvasThumb(page, viewCanvas)) > covered(bust) * 1.5, {
      what: 'the view to close in on the face',
    });
    await shot(page, 'framing-face');
    // The server's own frame is framed the same way.
    await page.locator('#server-render').check();
    await until(() => page.locator('#server-image').evaluate((img) => img.complete && img.naturalWidth > 100), {
      what: 'the server render',
    });
    await page.locator('#server-render').uncheck();
    // The wheel zooms out from the framing; choosing it again puts the camera back.
    const face = await canvasThumb(page, viewCanvas);
    const box = await page.locator(viewCanvas).boundingBox();
    await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
    for (let i = 0; i < 5; i++) await page.mouse.wheel(0, 200);
    await until(async () => covered(await canvasThumb(page, viewCanvas)) < covered(face) * 0.8, {
      what: 'the wheel to zoom out',
    });
    await settled('the zoom to finish');
    await page.locator('#framing').selectOption('bust');
    // As much of the picture is the head as at first (the camera is back where the bust puts it).
    await until(async () => Math.abs(covered(await canvasThumb(page, viewCanvas)) - covered(bust)) <= 0.05 * covered(bust), {
      what: 'the bust again',
    });
    await page.locator('#framing').selectOption('head');
    await until(async () => (await serverGet(editor.server.base, await sessionOf(page), '/scene')).scene.camera.framing === 'head');
    await page.reload();
    await until(async () => (await page.locator('#framing').inputValue()) === 'head', { what: 'the menu after a reload' });
    await finish(t);
  });

  test('the drag orbits and the wheel zooms the session camera, so server frames show what the view shows; undo, the sliders and the front view', async () => {
    const t = await fresh();
    const page = t.page;
    const camera = async () => (await serverGet(editor.server.base, await sessionOf(page), '/scene')).scene.camera;
    const serverImage = async () => {
      await until(() => page.locator('#server-image').evaluate((img) => img.complete && img.naturalWidth > 100), {
        what: 'the server render',
      });
      return canvasThumb(page, '#server-image');
    };
    await page.locator('#server-render').check();
    const frontFrame = await serverImage();
    const frontView = await canvasThumb(page, viewCanvas);
    // A 200-pixel drag across the view turns the camera, not half round the head (it was 180°).
    const box = await page.locator(viewCanvas).boundingBox();
    const y = box.y + box.height / 2;
    await page.mouse.move(box.x + box.width / 2 - 100, y);
    await page.mouse.down();
    for (let i = 1; i <= 10; i++) await page.mouse.move(box.x + box.width / 2 - 100 + 20 * i, y);
    await page.mouse.up();
    const turned = await until(async () => {
      const c = await camera();
      return Math.abs(c.azimuth) > 15 && c;
    }, { what: 'the session camera to turn' });
    assert.ok(Math.abs(turned.azimuth) < 90, `200 px turned it ${turned.azimuth}°`);
    assert.equal(turned.zoom, 1);
    await until(async () => near(Number(await page.locator('[data-scene=camera-azimuth] input').inputValue()), turned.azimuth, 0.6), {
      what: 'the Camera azimuth field to follow the orbit',
    });
    // The server's frame turned with it and shows what the view shows: the view fits the same
    // reach points as the server's camera does. (Measured: 133 of 2304 thumbnail pixels differ,
    // shading and edges; 397 when the view framed its own box and the server came closer.)
    await until(async () => thumbDifference(await serverImage(), frontFrame) > 100, { what: 'the server frame to turn' });
    await page.waitForTimeout(300);
    const view = await canvasThumb(page, viewCanvas);
    const frame = await serverImage();
    const message = `view↔frame ${thumbDifference(view, frame)}, view↔front frame ${thumbDifference(view, frontFrame)}`;
    await shot(page, 'camera-orbit');
    assert.ok(thumbDifference(view, frame) < 0.35 * thumbDifference(view, frontFrame), message);

    // The wheel zooms in; the session's camera keeps it, and one undo takes the whole wheel back.
    await page.mouse.move(box.x + box.width / 2, y);
    for (let i = 0; i < 3; i++) await page.mouse.wheel(0, -150);
    const closer = await until(async () => {
      const c = await camera();
      return c.zoom > 1.15 && c;
    }, { what: 'the wheel to zoom the session camera' });
    assert.ok(near(closer.azimuth, turned.azimuth, 0.1), 'zooming keeps the orbit');
    await page.waitForTimeout(400); // the wheel's last turn sent
    await page.locator('#undo').click();
    await until(async () => {
      const c = await camera();
      return c.zoom === 1 && near(c.azimuth, turned.azimuth, 0.1);
    }, { what: 'undo to take the zoom back, as one step' });

    // By keyboard: the Camera sliders, and Home for the front view.
    await page.locator('.lil-gui .title', { hasText: 'Camera' }).click();
    await typeNumber(page, '[data-scene=camera-elevation]', 30);
    await until(async () => (await camera()).elevation === 30, { what: 'the elevation field to move the camera' });
    await page.locator('#viewport').click({ position: { x: 5, y: 5 } });
    await page.keyboard.press('Home');
    await until(async () => {
      const c = await camera();
      return c.azimuth === 0 && c.elevation === 0 && c.zoom === 1;
    }, { what: 'Home to put the camera in front' });
    await until(async () => thumbDifference(await canvasThumb(page, viewCanvas), frontView) < 20, { what: 'the front view again' });
    // And the button does the same, from anywhere.
    await typeNumber(page, '[data-scene=camera-azimuth]', -60);
    await until(async () => (await camera()).azimuth === -60);
    await page.locator('#reset-view').click();
    await until(async () => (await camera()).azimuth === 0, { what: 'the Front view button' });
    await finish(t);
  });

});
