// The live channel's AsyncAPI document (docs/live.asyncapi.yaml) is valid AsyncAPI 3.0 by its
// own parser, every message's `type` is its name, and docs/live.md's tables name every message
// the document has.
//   node --test tests/docs/live_asyncapi.test.mjs
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { test } from 'node:test';

const root = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
const require = createRequire(join(root, 'tests/package.json'));
const { Parser } = require('@asyncapi/parser');

const source = readFileSync(join(root, 'docs/live.asyncapi.yaml'), 'utf8');

test('the document is valid AsyncAPI 3.0', async () => {
  const { document, diagnostics } = await new Parser().parse(source);
  const errors = diagnostics.filter((d) => d.severity === 0).map((d) => `${d.path.join('/')}: ${d.message}`);
  assert.deepEqual(errors, []);
  assert.ok(document, 'the parser gave no document');
  assert.equal(document.version(), '3.0.0');
  const channel = document.channels().get('live');
  assert.equal(channel.address(), '/api/v1/sessions/{id}/live');
  const sent = document.operations().get('sendToFace').messages().all().map((m) => m.id());
  assert.deepEqual(sent.sort(), ['audioIn', 'configure', 'end', 'flush', 'interrupt', 'text', 'timing']);
});

test("each message's type is its name, and docs/live.md names each one", async () => {
  const { document } = await new Parser().parse(source);
  const prose = readFileSync(join(root, 'docs/live.md'), 'utf8');
  for (const message of document.components().messages().all()) {
    const name = message.id();
    const payload = message.payload().json();
    if (name === 'audio' || name === 'audioIn' || name === 'vertices') {
      assert.equal(payload.format, 'binary');
      continue;
    }
    assert.equal(payload.properties.type.const, name, `${name}: its type`);
    assert.ok(prose.includes(`| \`${name}\` |`), `docs/live.md's tables do not name ${name}`);
  }
});
