// The face a session animates: the built-in head or an avatar uploaded as a .glb. A session's
// model is chosen when it starts, so choosing another (or uploading one) starts a new session on
// it. Uploads' tokens (which delete or re-rig them over the API) are kept in this browser.

const kTokensKey = 'mien.model-tokens';

export class ModelPicker {
  // select: the <select> of models; api: the editor's Api.
  constructor(select, api) {
    this.select = select;
    this.api = api;
    this.models = [];
  }

  // Lists the server's models in the select, with `current` chosen.
  async refresh(current) {
    const { models } = await this.api.get('/models');
    this.models = models;
    this.select.replaceChildren(
      ...models.map((m) => {
        const option = document.createElement('option');
        option.value = m.id;
        option.textContent = m.builtin ? `${m.name} (built in)` : m.name;
        option.title = `${m.vertices} vertices, ${m.morph_targets} morph targets; drives ${m.driven_parameters.length} parameters`;
        return option;
      }),
    );
    this.select.value = current;
  }

  // Uploads `file` as a model; returns its summary. The server's reason comes back as an ApiError.
  async upload(file) {
    const name = file.name.replace(/\.glb$/i, '').slice(0, 64) || 'avatar';
    const created = await this.api.request('POST', `/models?name=${encodeURIComponent(name)}`, {
      body: file,
      headers: { 'Content-Type': 'model/gltf-binary' },
    });
    const tokens = readTokens();
    tokens[created.id] = created.token;
    localStorage.setItem(kTokensKey, JSON.stringify(tokens));
    return created;
  }
}

// The token this browser holds for upload `id` (null: not uploaded from here).
export function tokenFor(id) {
  return readTokens()[id] ?? null;
}
export function forgetToken(id) {
  const tokens = readTokens();
  delete tokens[id];
  localStorage.setItem(kTokensKey, JSON.stringify(tokens));
}

function readTokens() {
  try {
    return JSON.parse(localStorage.getItem(kTokensKey) || '{}') || {};
  } catch {
    return {};
  }
}
