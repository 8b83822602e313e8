#!/usr/bin/env node
// Remakes docs/editor.png, the README's picture of the editor: Debian's Chromium at 1280×800
// against a fresh `mien serve` (build/bin/mien), idle life on, a sentence spoken and paused
// mid-word, the light, material and animation panels in view and the jaw's curve plotted.
//   node docs/editor/make-screenshot.mjs      (needs build/bin/mien, web/ and tests/node_modules)
import { join } from 'node:path';
import { launchBrowser, openEditor, root, startServer, until } from '../../tests/e2e/support.mjs';

const server = await startServer();
const browser = await launchBrowser();
try {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await openEditor(context, server.base);
  await page.locator('[data-setting=idle] input').check();
  await page.locator('#speech-text').fill('Hello, how are you today?');
  await page.locator('#speak').click();
  await until(async () => (await page.locator('#frame-counter').textContent()).includes('/'), { what: 'the clip', ms: 30000 });
  // Mid-sentence: the timeline focused and stepped to frame 18.
  await page.locator('#timeline').focus();
  for (let i = 0; i < 18; i++) await page.keyboard.press('ArrowRight');
  await until(async () => (await page.locator('#frame-counter').textContent()).startsWith('frame 18'));
  // The clip's notice, once it has come, goes away by itself.
  await until(async () => (await page.locator('.message').count()) > 0, { what: 'the notice', ms: 10000 });
  await until(async () => (await page.locator('.message').count()) === 0, { what: 'the notice to go', ms: 20000 });
  // The panels below the sliders: the light, the material and the animation's settings.
  await page.evaluate(() => {
    const light = [...document.querySelectorAll('.lil-gui .title')].find((t) => t.textContent === 'Light');
    document.getElementById('controls').scrollTop = light.offsetTop - 190;
  });
  await page.locator('#timeline').blur();
  await page.waitForTimeout(1500);
  await page.screenshot({ path: join(root, 'docs/editor.png') });
  console.log('wrote docs/editor.png');
} finally {
  await browser.close();
  await server.stop();
}
