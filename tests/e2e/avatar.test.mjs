// Your own avatar in the editor: a .glb uploaded from the toolbar becomes a new session's face,
// the view draws it, it speaks, and the export menu gives it back as GIF, as WebM with its voice
// (read by ffprobe) and as glb (validated, and played by three.js to the avatar's /mesh). A file
// the rig cannot use gets the server's reason and leaves the session as it was. The avatars come
// from tools/test_avatar (make_test_avatar: the default head rebuilt as a Ready Player Me file).
//   node --test tests/e2e/avatar.test.mjs
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { readFile } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { after, before, describe, test } from 'node:test';
import { threePositions, validate, worstError } from './gltf_check.mjs';
import {
  assertAccessible,
  canvasThumb,
  launchBrowser,
  openEditor,
  root,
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
let avatars;

before(async () => {
  const maker =
    process.env.MIEN_TEST_MAKE_AVATAR ||
    join(dirname(process.env.MIEN_BIN || join(root, 'build/bin/mien')), 'make_test_avatar');
  avatars = mkdtempSync(join(tmpdir(), 'mien-e2e-avatars-'));
  execFileSync(maker, [avatars]);
  execFileSync(maker, ['--tiny', avatars]);
  server = await startServer();
  browser = await launchBrowser();
});
after(async () => {
  await browser?.close();
  await server?.stop();
  if (avatars) rmSync(avatars, { recursive: true, force: true });
});

const probe = (file) =>
  JSON.parse(execFileSync('ffprobe', ['-v', 'error', '-show_streams', '-of', 'json', file], { encoding: 'utf8' }));

async function exportAs(page, format) {
  await page.locator('#export').click(); // the export dialog
  await page.locator('#export-format').selectOption(format);
  const [download] = await Promise.all([
    page.waitForEvent('download', { timeout: 120000 }),
    page.locator('#export-start').click(),
  ]);
  return { name: download.suggestedFilename(), path: await download.path() };
}

describe('your own avatar', () => {
  test('an uploaded avatar is drawn, speaks, and exports as GIF, WebM and glb', async () => {
    const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, acceptDownloads: true });
    const page = await openEditor(context, server.base);
    const before = await sessionOf(page);
    await page.waitForTimeout(500);
    const headThumb = await canvasThumb(page, viewCanvas);

    // Upload from the toolbar: a new session on the avatar, which the model menu names.
    await page.locator('#upload-model').setInputFiles(join(avatars, 'avatar-draco.glb'));
    const session = await until(
      async () => {
        const s = await sessionOf(page);
        return s.id !== before.id && s;
      },
      { what: 'the new session', ms: 30000 },
    );
    const state = await serverGet(server.base, session, '');
    const { models } = await (await fetch(`${server.base}/api/v1/models`)).json();
    const avatar = models.find((m) => m.id === state.model);
    assert.ok(avatar && !avatar.builtin, `the session animates the upload (${state.model})`);
    assert.equal(avatar.name, 'avatar-draco', 'named by its file');
    await until(async () => (await page.locator('#model').inputValue()) === avatar.id, { what: 'the model menu' });
    // A textured avatar opens textured: its eyes and brows are in its texture, not blank white.
    assert.equal(state.scene.mode, 'textured');
    assert.equal(await page.locator('#mode').inputValue(), 'textured');
    assert.match(await page.locator('#model option:checked').textContent(), /avatar-draco/);

    // The view draws the avatar: its own textures, another face than the built-in head's.
    await page.locator('#mode').selectOption('textured');
    await page.waitForTimeout(1500);
    const avatarThumb = await canvasThumb(page, viewCanvas);
    assert.ok(thumbDifference(headThumb, avatarThumb) > 20, 'the view changed to the avatar');
    await shot(page, 'avatar-uploaded');
    await assertAccessible(page, 'an uploaded avatar');

    // It speaks: the clip's mouth moves the avatar's mesh.
    await page.locator('#speech-text').fill('Hello, I am your own avatar.');
    await page.locator('#speak').click();
    const clips = await until(
      async () => {
        const found = (await serverGet(server.base, session, '/speech')).clips;
        return found.length > 0 && found;
      },
      { what: 'the clip', ms: 30000 },
    );
    const fps = (await serverGet(server.base, session, '/animation')).fps;
    const talking = Math.round(clips[0].start + (clips[0].duration * fps) / 2);
    const rest = await serverGet(server.base, session, '/mesh?frame=0&format=json');
    const mouth = await serverGet(server.base, session, `/mesh?frame=${talking}&format=json`);
    assert.equal(mouth.vertices, avatar.vertices, "the session's mesh is the avatar's");
    assert.ok(worstError(rest.positions, mouth.positions) > 0, 'speech moves the avatar');

    // Export: GIF, WebM with its voice, glb of the avatar.
    const gif = await exportAs(page, 'gif');
    assert.equal(gif.name, 'mien-animation.gif');
    assert.equal(readFileSync(gif.path).subarray(0, 6).toString('latin1'), 'GIF89a');

    const webm = await exportAs(page, 'webm');
    const streams = probe(webm.path).streams;
    assert.deepEqual(streams.map((s) => s.codec_name).sort(), ['opus', 'vp9'], 'video with its voice');

    const glb = readFileSync((await exportAs(page, 'glb')).path);
    await validate(glb);
    const detail = await (await fetch(`${server.base}/api/v1/models/${avatar.id}`)).json();
    const size = detail.bounds.max[1] - detail.bounds.min[1];
    const frames = [0, talking, Math.round(talking / 2)];
    const three = await threePositions(page, glb, frames.map((f) => f / fps));
    for (let k = 0; k < frames.length; k++) {
      const mien = (await serverGet(server.base, session, `/mesh?frame=${frames[k]}&format=json`)).positions;
      assert.equal(three.positions[k].length, mien.length, "the glb holds the avatar's vertices");
      const error = worstError(three.positions[k], mien) / size;
      assert.ok(error < 0.005, `frame ${frames[k]}: three.js is off by ${(error * 100).toFixed(3)}% of its height`);
    }
    await shot(page, 'avatar-exported');
    assert.deepEqual(page.problems, []);
    await context.close();
  });

  test('the Rig dialog shows what each parameter drives, edits and resets an upload’s rig, and deletes the upload', async () => {
    const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
    const page = await openEditor(context, server.base);
    const modelsNow = async () => (await (await fetch(`${server.base}/api/v1/models`)).json()).models;
    // The built-in head's rig is shown, not changed.
    await page.locator('#rig').click();
    await until(() => page.locator('#rig-dialog').evaluate((d) => d.open), { what: 'the Rig dialog' });
    assert.match(await page.locator('#rig-note').textContent(), /built-in head’s rig is shown/);
    assert.ok(await page.locator('#rig-save').isDisabled(), 'no saving the built-in rig');
    await page.keyboard.press('Escape');

    const before = await sessionOf(page);
    await page.locator('#upload-model').setInputFiles(join(avatars, 'avatar.glb'));
    await until(async () => (await sessionOf(page)).id !== before.id, { what: 'the session on the upload', ms: 30000 });
    const session = await sessionOf(page);
    const id = (await serverGet(server.base, session, '')).model;
    const mapping = async () => (await fetch(`${server.base}/api/v1/models/${id}/mapping`)).json();
    const derived = await mapping();
    assert.ok(derived.parameters.jawangle.morphs.length > 0, 'the jaw drives a morph target');

    await page.locator('#rig').click();
    await page.locator('#rig-parameter').selectOption('jawangle');
    const rows = page.locator('#rig-morphs .rig-row');
    assert.equal(await rows.count(), derived.parameters.jawangle.morphs.length);
    assert.equal(await rows.first().locator('select').inputValue(), derived.parameters.jawangle.morphs[0].target);
    await assertAccessible(page, 'the Rig dialog on an upload');
    // A key that does not read is named, and nothing is sent.
    await rows.first().locator('input').fill('0:0, 25:zero');
    await page.locator('#rig-save').click();
    await until(async () => /jawangle, morph target 1: write each key as value:weight/.test(await page.locator('.message.error').last().textContent()), {
      what: 'the bad key named',
    });
    assert.deepEqual(await mapping(), derived, 'nothing changed on the server');
    // Half the jaw's weight, and a bone that tilts the head with the smile: saved, and drawn.
    // With the jaw open, the session's mesh is the rig's: it changes when the rig does.
    const auth = { Authorization: `Bearer ${session.token}`, 'Content-Type': 'application/json' };
    const base = `${server.base}/api/v1/sessions/${session.id}`;
    assert.equal((await fetch(`${base}/parameters`, { method: 'PATCH', headers: auth, body: '{"jawangle": 20}' })).status, 200);
    const mesh = async () => Buffer.from(await (await fetch(`${base}/mesh?format=f32`, { headers: auth })).arrayBuffer());
    const openMesh = await mesh();
    await rows.first().locator('input').fill('0:0, 25:0.5');
    await page.locator('#rig-parameter').selectOption('smile');
    await page.locator('#rig-add-bone').click();
    const bone = page.locator('#rig-bones .rig-row').last();
    await bone.locator('select').selectOption('head');
    await bone.locator('input[aria-label="degrees per unit"]').fill('20');
    await page.locator('#rig-save').click();
    const edited = await until(async () => {
      const m = await mapping();
      return m.parameters.jawangle.morphs[0].keys[1][1] === 0.5 && m;
    }, { what: 'the edited rig on the server' });
    assert.ok(edited.parameters.smile.bones.some((b) => b.joint === 'head' && b.degrees_per_unit === 20), JSON.stringify(edited.parameters.smile));
    assert.equal((await modelsNow()).find((m) => m.id === id).mapping_edited, true);
    assert.ok(!(await mesh()).equals(openMesh), 'the half-weighted jaw opens less');
    // Derived rig takes it back.
    await page.locator('#rig-reset').click();
    await until(async () => !(await modelsNow()).find((m) => m.id === id).mapping_edited, { what: 'the derived rig again' });
    assert.deepEqual((await mapping()).parameters, derived.parameters);
    assert.ok((await mesh()).equals(openMesh), 'the derived rig draws as before');

    // Delete model…: confirmed, the upload and this browser's session on it are gone, and the
    // editor goes on with the built-in head.
    page.once('dialog', (d) => d.accept());
    await page.locator('#rig-delete-model').click();
    await until(async () => !(await modelsNow()).some((m) => m.id === id), { what: 'the upload deleted' });
    const now = await sessionOf(page);
    assert.notEqual(now.id, session.id);
    assert.equal((await serverGet(server.base, now, '')).model, 'default');
    assert.equal((await fetch(`${server.base}/api/v1/sessions/${session.id}`, { headers: { Authorization: `Bearer ${session.token}` } })).status, 404);
    await until(async () => !(await page.locator('#model').innerHTML()).includes(id), { what: 'the menu without it' });
    assert.deepEqual(page.problems, []);
    await context.close();
  });

  test('a T-posed avatar stands with its arms lowered, says so, and exports the file’s own pose only when asked', async () => {
    const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, acceptDownloads: true });
    const page = await openEditor(context, server.base);
    const before = await sessionOf(page);
    await page.locator('#upload-model').setInputFiles(join(avatars, 'avatar-tpose.glb'));
    await until(async () => (await sessionOf(page)).id !== before.id, { what: 'the session on the upload', ms: 30000 });
    const id = (await serverGet(server.base, await sessionOf(page), '')).model;
    const described = await (await fetch(`${server.base}/api/v1/models/${id}`)).json();
    assert.deepEqual(described.rest_pose.map((r) => r.bone), ['LeftArm', 'RightArm']);
    // Zoomed out, the server's picture shows the arms hanging beside the body, not outstretched.
    await page.locator('#server-render').check();
    await page.locator('.lil-gui .title', { hasText: 'Camera' }).click();
    await page.locator('[data-scene=camera-zoom] input').fill('0.25');
    await page.locator('[data-scene=camera-zoom] input').press('Enter');
    await page.waitForTimeout(1500);
    await shot(page, 'avatar-arms-relaxed');
    await page.locator('#rig').click();
    await until(() => page.locator('#rig-dialog').evaluate((d) => d.open), { what: 'the Rig dialog' });
    assert.match(await page.locator('#rig-pose').textContent(), /LeftArm 90° from hanging.*lowered to 12°/);
    await page.keyboard.press('Escape');
    // The glb: arms down as shown, or out as the file has them when the dialog says so.
    const widest = async (restPose) => {
      await page.locator('#export').click();
      await page.locator('#export-format').selectOption('glb');
      await page.locator('#export-rest-pose').selectOption(restPose);
      const [download] = await Promise.all([page.waitForEvent('download', { timeout: 60000 }), page.locator('#export-start').click()]);
      return readFile(await download.path());
    };
    const relaxed = await widest('relaxed');
    const filed = await widest('file');
    const reach = (glb) => {
      const json = JSON.parse(glb.subarray(20, 20 + glb.readUInt32LE(12)).toString('utf8'));
      return Math.max(...json.accessors.filter((a) => a.type === 'VEC3' && a.max && a.min).map((a) => Math.max(Math.abs(a.max[0]), Math.abs(a.min[0]))));
    };
    assert.ok(reach(relaxed) < 31, `relaxed reach ${reach(relaxed)}`);
    assert.ok(reach(filed) > 40, `the file's reach ${reach(filed)}`);
    await context.close();
  });

  test('a file the rig cannot use gets the reason, and the session stays', async () => {
    const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
    const page = await openEditor(context, server.base);
    const before = await sessionOf(page);
    await page.locator('#upload-model').setInputFiles(join(avatars, 'nameless.glb'));
    const text = await until(async () => (await page.locator('.message.error').count()) > 0 && page.locator('.message.error').first().textContent(), {
      what: 'the error message',
      ms: 20000,
    });
    assert.match(text, /Uploading the avatar/);
    assert.match(text, /looked for ARKit's 52 blendshape names/);
    assert.match(text, /Key 1/, 'what the file has');
    assert.equal((await sessionOf(page)).id, before.id, 'the session stays');
    await shot(page, 'avatar-refused');
    await assertAccessible(page, 'the message refusing an upload');
    // The failed upload is the one problem the page saw: the 422 it asked for.
    assert.ok(page.problems.every((p) => /422/.test(p)), page.problems.join('\n'));
    await context.close();
  });
});
