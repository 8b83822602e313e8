// The Rig dialog: the session model's mapping (GET /models/{id}/mapping) a parameter at a time,
// the morph targets it drives (a weight at each parameter value) and the bones it turns; Save rig
// puts the whole table back (PUT), Derived rig goes back to the rig the model's names give
// (DELETE), and Delete model… deletes an upload. Changing needs the upload's token, which this
// browser keeps for what it uploaded; the built-in head's rig is shown, not changed.
import { ApiError } from './api.js';
import { guarded, message } from './messages.js';
import { forgetToken, tokenFor } from './models.js';
import { $, api, state } from './state.js';

function build(tag, props, children) {
  const e = Object.assign(document.createElement(tag), props);
  e.append(...children);
  return e;
}
const option = (value, text = value) => build('option', { value, textContent: text }, []);

// "0:0, 1:1" ⇄ [[0, 0], [1, 1]]: a weight at each parameter value.
const keysText = (keys) => keys.map(([v, w]) => `${v}:${w}`).join(', ');
function parseKeys(text, where) {
  const pairs = text.split(',').map((p) => p.trim()).filter(Boolean);
  const keys = pairs.map((pair) => {
    const [v, w, extra] = pair.split(':').map((x) => x.trim());
    const value = Number(v);
    const weight = Number(w);
    if (extra !== undefined || v === '' || w === undefined || w === '' || !Number.isFinite(value) || !Number.isFinite(weight)) {
      throw new Error(`${where}: write each key as value:weight, e.g. 0:0, 1:1 (got “${pair}”)`);
    }
    return [value, weight];
  });
  if (keys.length === 0) throw new Error(`${where}: give at least one value:weight key, e.g. 0:0, 1:1`);
  return keys;
}

export function rigActions({ startSession, reloadModel }) {
  const dialog = $('rig-dialog');
  let mapping = null; // the table as the server gave it, with this dialog's edits
  let shown = null; // the parameter whose drivers the rows show
  let model = null; // its summary: {id, name, builtin}
  let token = null;

  const label = (name) => state.model.parameters.find((p) => p.name === name)?.label;
  const removeButton = (what, row) =>
    build('button', { type: 'button', className: 'rig-edit', textContent: '✕', title: `Remove this ${what}`, ariaLabel: `Remove this ${what}`, onclick: () => row.remove() }, []);

  function morphRow(driver) {
    const row = build('div', { className: 'rig-row morph' }, []);
    const target = build('select', { ariaLabel: 'Morph target' }, mapping.morph_targets.map((t) => option(t)));
    target.value = driver.target;
    const keys = build('input', { type: 'text', value: keysText(driver.keys), ariaLabel: 'Keys: value:weight pairs', title: 'The weight at each parameter value, e.g. 0:0, 1:1 (held flat outside them)' }, []);
    row.append(target, keys, removeButton('morph target', row));
    return row;
  }
  function boneRow(driver) {
    const row = build('div', { className: 'rig-row bone' }, []);
    const joint = build('select', { ariaLabel: 'Bone' }, mapping.joints.map((j) => option(j)));
    joint.value = driver.joint;
    const number = (value, name, step = 'any') => build('input', { type: 'number', value: String(value), step, ariaLabel: name, title: name }, []);
    row.append(
      joint,
      ...driver.axis.map((v, i) => number(v, `axis ${'xyz'[i]}`)),
      number(driver.degrees_per_unit, 'degrees per unit'),
      removeButton('bone', row),
    );
    return row;
  }

  // The rows as drivers; a key that does not read is an error naming the row.
  function readRows() {
    const where = `${shown}`;
    const morphs = [...$('rig-morphs').children].map((row, i) => ({
      target: row.querySelector('select').value,
      keys: parseKeys(row.querySelector('input').value, `${where}, morph target ${i + 1}`),
    }));
    const bones = [...$('rig-bones').children].map((row) => {
      const [x, y, z, degrees] = [...row.querySelectorAll('input')].map((input) => Number(input.value));
      return { joint: row.querySelector('select').value, axis: [x, y, z], degrees_per_unit: degrees };
    });
    return { morphs, bones };
  }
  function keepRows() {
    if (shown === null) return;
    const drivers = readRows();
    if (drivers.morphs.length || drivers.bones.length) mapping.parameters[shown] = drivers;
    else delete mapping.parameters[shown];
  }
  function showParameter(name) {
    shown = name;
    const drivers = mapping.parameters[name] ?? { morphs: [], bones: [] };
    $('rig-morphs').replaceChildren(...(drivers.morphs ?? []).map(morphRow));
    $('rig-bones').replaceChildren(...(drivers.bones ?? []).map(boneRow));
    setEditable(token !== null && !model.builtin);
  }
  function fillParameters() {
    const names = [...new Set([...state.model.parameters.map((p) => p.name), ...Object.keys(mapping.parameters)])];
    const select = $('rig-parameter');
    select.replaceChildren(
      ...names.map((n) => {
        const d = mapping.parameters[n];
        const count = d ? (d.morphs?.length ?? 0) + (d.bones?.length ?? 0) : 0;
        return option(n, `${label(n) ? `${label(n)} (${n})` : n}${count ? ` · ${count}` : ' · drives nothing'}`);
      }),
    );
    select.value = shown ?? names[0];
  }
  function setEditable(editable) {
    dialog.querySelectorAll('.rig-edit, .rig-rows select, .rig-rows input').forEach((e) => (e.disabled = !editable));
  }

  async function load() {
    mapping = await api.get(`/models/${model.id}/mapping`);
    shown = null;
    fillParameters();
    showParameter($('rig-parameter').value);
  }

  const open = guarded('Opening the rig', async () => {
    const id = state.session.model;
    const { models } = await api.get('/models');
    model = models.find((m) => m.id === id) ?? { id, name: id, builtin: false };
    token = model.builtin ? null : tokenFor(id);
    $('rig-title').textContent = `Rig of ${model.name}`;
    $('rig-note').textContent = model.builtin
      ? 'The built-in head’s rig is shown here; it is the asset’s and is not changed. Upload an avatar to edit its rig.'
      : token === null
        ? 'This browser did not upload this model, so it cannot change it: that takes the upload’s token.'
        : 'Edit a parameter’s drivers, then Save rig: the view, frames and exports use it at once.';
    // What the reader changed of the file's rest pose (a T- or A-pose's raised arms lowered).
    const { rest_pose: pose = [] } = await api.get(`/models/${id}`);
    $('rig-pose').hidden = pose.length === 0;
    $('rig-pose').textContent = pose.length
      ? `The file stands with raised arms: ${pose
          .map((r) => `${r.bone} ${Math.round(r.from_vertical)}° from hanging`)
          .join(', ')}; they are shown lowered to ${Math.round(pose[0].to_vertical)}°. Export… keeps the file's own pose for glTF when asked.`
      : '';
    await load();
    dialog.showModal();
  });

  const headers = () => ({ Authorization: `Bearer ${token}` });
  const afterChange = async (reply, words) => {
    mapping = reply;
    fillParameters();
    showParameter(shown);
    await reloadModel();
    message(words, 'info', 4);
  };
  const save = guarded('Saving the rig', async () => {
    keepRows();
    const reply = await api.request('PUT', `/models/${model.id}/mapping`, { body: { parameters: mapping.parameters }, headers: headers() });
    await afterChange(reply, `Saved the rig of “${model.name}”.`);
  });
  const reset = guarded('Going back to the derived rig', async () => {
    const reply = await api.request('DELETE', `/models/${model.id}/mapping`, { headers: headers() });
    await afterChange(reply, `“${model.name}” has the rig its names give again.`);
  });
  const remove = guarded('Deleting the model', async () => {
    const sure = window.confirm(
      `Delete “${model.name}” from the server? This browser’s session on it is deleted too, and the editor goes on with the built-in head.`,
    );
    if (!sure) return;
    dialog.close();
    const old = api.session;
    await startSession({ fresh: true, model: 'default' });
    await api.request('DELETE', `/sessions/${old.id}`, { headers: { Authorization: `Bearer ${old.token}` } }).catch((e) => {
      if (!(e instanceof ApiError && e.status === 404)) throw e;
    });
    await api.request('DELETE', `/models/${model.id}`, { headers: headers() });
    forgetToken(model.id);
    await startSession(); // the menu without it
    message(`Deleted “${model.name}”.`, 'info', 4);
  });

  $('rig-parameter').onchange = guarded('Showing the parameter', () => {
    const next = $('rig-parameter').value;
    try {
      keepRows();
    } catch (e) {
      $('rig-parameter').value = shown; // stay on the rows that do not read
      throw e;
    }
    fillParameters();
    $('rig-parameter').value = next;
    showParameter(next);
  });
  $('rig-add-morph').onclick = () =>
    $('rig-morphs').append(morphRow({ target: mapping.morph_targets[0] ?? '', keys: [[0, 0], [1, 1]] }));
  $('rig-add-bone').onclick = () =>
    $('rig-bones').append(boneRow({ joint: mapping.joints[0] ?? '', axis: [1, 0, 0], degrees_per_unit: 1 }));
  $('rig-save').onclick = save;
  $('rig-reset').onclick = reset;
  $('rig-delete-model').onclick = remove;
  $('rig').onclick = open;
}
