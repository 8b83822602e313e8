// A small script against Mien's API, written with the types openapi-typescript generates from
// the served OpenAPI document (./mien-api.d.ts, made by tests/api/typed_client.mjs). It must
// type-check with tsc --strict, and it runs against a real server.
import type { components, paths } from './mien-api';

type SessionCreated = components['schemas']['SessionCreated'];
type Parameters = components['schemas']['Parameters'];
type ParameterPatch = paths['/api/v1/sessions/{id}/parameters']['patch'];
type PatchBody = NonNullable<ParameterPatch['requestBody']>['content']['application/json'];
type PatchAnswer = ParameterPatch['responses'][200]['content']['application/json'];
type KeyFrameInput = components['schemas']['KeyFrameInput'];
type KeyFrames = paths['/api/v1/sessions/{id}/keyframes']['post']['responses'][201]['content']['application/json'];
type Problem = components['schemas']['Problem'];

// Unknown parameters are not in the type: the model's names are the schema's.
// @ts-expect-error 'nose' is not a parameter of the model
const notAFace: Parameters = { nose: 1 };
void notAFace;

async function call<T>(url: string, init: RequestInit): Promise<{ status: number; body: T }> {
  const response = await fetch(url, init);
  return { status: response.status, body: (await response.json()) as T };
}

export async function run(base: string): Promise<string> {
  const created = await call<SessionCreated>(`${base}/api/v1/sessions`, { method: 'POST', body: '{}' });
  const auth = { Authorization: `Bearer ${created.body.token}` };
  const session = `${base}/api/v1/sessions/${created.body.id}`;

  const patch: PatchBody = { jawangle: 12, smile: 0.5 };
  const changed = await call<PatchAnswer>(`${session}/parameters`, {
    method: 'PATCH',
    headers: auth,
    body: JSON.stringify(patch),
  });
  const jaw: number = changed.body.parameters.jawangle;  // every parameter is in an answer

  const key: KeyFrameInput = { frame: 10, parameters: { jawangle: 20 } };
  const keys = await call<KeyFrames>(`${session}/keyframes`, { method: 'POST', headers: auth, body: JSON.stringify(key) });
  const frames: number[] = keys.body.keyframes.map((k) => k.frame);

  const refused = await call<Problem>(`${session}/parameters`, {
    method: 'PATCH',
    headers: auth,
    body: JSON.stringify({ jawangle: 99 }),
  });
  const pointer = refused.body.errors?.[0]?.pointer ?? '';

  return JSON.stringify({ patched: changed.status, jaw, added: keys.status, frames, refused: refused.status, pointer });
}
