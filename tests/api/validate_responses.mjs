// Checks every response the API tests received (tests/api/api_support.hpp logs them to
// MIEN_API_RESPONSE_LOG) against the OpenAPI document the server serves: the status must be
// documented for its route, the content type among that answer's, and a JSON body valid
// against its schema (ajv, JSON Schema 2020-12 as OpenAPI 3.1 uses it). So the document
// cannot drift from what the server does.
//   node validate_responses.mjs LOG_DIR   (MIEN_BIN names the mien binary)
import { readdirSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import Ajv2020 from 'ajv/dist/2020.js';
import addFormats from 'ajv-formats';
import { startServer } from './server.mjs';

const logDir = process.argv[2];
const mien = process.env.MIEN_BIN;
if (!logDir || !mien) {
  console.error('usage: MIEN_BIN=… node validate_responses.mjs LOG_DIR');
  process.exit(2);
}

// The document, from a server of our own (the one the tests used is gone by now).
async function fetchDocument() {
  const server = await startServer(mien);
  try {
    return await (await fetch(`${server.base}/api/v1/openapi.json`)).json();
  } finally {
    server.stop();
  }
}

const doc = await fetchDocument();
const ajv = new Ajv2020({ strict: false, allErrors: true });
addFormats(ajv);
ajv.addSchema({ $id: 'openapi', components: doc.components });

const routes = Object.entries(doc.paths).map(([template, operations]) => ({
  template,
  pattern: new RegExp('^' + template.replace(/\{[^}]+\}/g, '[^/]+') + '$'),
  operations,
}));
// Literal segments win over {parameters} (e.g. /model/mesh over /model/{x}): fewest braces first.
routes.sort((a, b) => (a.template.match(/\{/g) || []).length - (b.template.match(/\{/g) || []).length);

const validators = new Map();
function validatorFor(ref) {
  if (!validators.has(ref)) validators.set(ref, ajv.getSchema('openapi' + ref));
  return validators.get(ref);
}

const failures = [];
let checked = 0, bodies = 0;
const seen = new Set();
for (const file of readdirSync(logDir).filter((f) => f.endsWith('.jsonl'))) {
  for (const line of readFileSync(join(logDir, file), 'utf8').split('\n')) {
    if (!line) continue;
    const r = JSON.parse(line);
    const where = `${r.method} ${r.path} → ${r.status}`;
    const route = routes.find((candidate) => candidate.pattern.test(r.path));
    if (!route) continue;  // static files of the editor, deliberate 404s of unknown paths
    const operation = route.operations[r.method.toLowerCase()];
    if (!operation) {
      if (r.status !== 405) failures.push(`${where}: no ${r.method} on ${route.template}, yet not 405`);
      continue;
    }
    ++checked;
    seen.add(`${r.method} ${route.template} ${r.status}`);
    const answer = operation.responses[String(r.status)];
    if (!answer) {
      failures.push(`${where}: status ${r.status} is not documented for ${r.method} ${route.template}`);
      continue;
    }
    const type = (r.content_type || '').split(';')[0].trim();
    if (!answer.content) {
      if (type && r.status !== 304 && r.status !== 204)
        failures.push(`${where}: documented without a body, but answered ${type}`);
      continue;
    }
    const content = answer.content[type];
    if (!content) {
      failures.push(`${where}: content type '${type}' is not among ${Object.keys(answer.content).join(', ')}`);
      continue;
    }
    if (!('body' in r)) continue;
    const ref = content.schema && content.schema.$ref;
    if (!ref) continue;
    const validate = validatorFor(ref);
    ++bodies;
    if (!validate(r.body)) {
      const errors = validate.errors.slice(0, 5).map((e) => `${e.instancePath || '/'} ${e.message}`).join('; ');
      failures.push(`${where}: body does not match ${ref}: ${errors}`);
    }
  }
}

// Every route of the document answered at least once with a success in the API tests (101: the
// live channel's WebSocket handshake, logged by its tests).
const successes = new Set([...seen].filter((s) => /\s([23]\d\d|101)$/.test(s)).map((s) => s.replace(/\s\d+$/, '')));
for (const { template, operations } of routes)
  for (const method of Object.keys(operations))
    if (!successes.has(`${method.toUpperCase()} ${template}`))
      failures.push(`${method.toUpperCase()} ${template}: no successful answer reached the API tests`);

const unique = [...new Set(failures)];
for (const f of unique.slice(0, 50)) console.error('FAIL ' + f);
console.log(`${checked} responses checked (${bodies} JSON bodies against their schemas), ${unique.length} problems`);
if (checked === 0) {
  console.error('FAIL: no responses were logged');
  process.exit(1);
}
process.exit(unique.length ? 1 : 0);
