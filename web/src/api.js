// The Mien HTTP API, as the editor uses it. Every failure becomes an ApiError whose message is
// plain words made from the server's RFC 9457 problem body (detail plus each field's pointer).

export class ApiError extends Error {
  constructor(status, problem, message) {
    super(message);
    this.status = status;
    this.problem = problem;
  }
}

// "fps: value 500 is outside its range 1..120" for each {pointer, message}; the detail otherwise.
export function describeProblem(problem, status) {
  if (!problem || typeof problem !== 'object') return `The server answered ${status}.`;
  if (Array.isArray(problem.errors) && problem.errors.length > 0) {
    return problem.errors
      .map((e) => (e.pointer ? `${e.pointer.replace(/^\//, '')}: ${e.message}` : e.message))
      .join('\n');
  }
  return problem.detail || problem.title || `The server answered ${status}.`;
}

export class Api {
  constructor(base = '/api/v1') {
    this.base = base;
    this.session = null; // {id, token}
  }

  sessionPath(path = '') {
    return `/sessions/${this.session.id}${path}`;
  }

  // raw: 'json' (default), 'arraybuffer', 'blob', 'text' or 'response'.
  async request(method, path, { body, headers = {}, raw = 'json', signal } = {}) {
    const h = { ...headers };
    if (!h.Authorization && this.session && (path.startsWith('/sessions/') || path.startsWith('/jobs/'))) {
      h.Authorization = `Bearer ${this.session.token}`;
    }
    let payload;
    if (body instanceof FormData) {
      payload = body; // multipart/form-data: the browser writes the boundary into Content-Type
    } else if (body instanceof Blob || body instanceof ArrayBuffer) {
      payload = body; // a file as it is: the caller names its Content-Type
    } else if (body !== undefined) {
      payload = typeof body === 'string' ? body : JSON.stringify(body);
      h['Content-Type'] = 'application/json';
    } else if (method !== 'GET') {
      payload = ''; // a Content-Length: 0, which the server needs on bodiless requests
    }
    let response;
    try {
      response = await fetch(this.base + path, { method, headers: h, body: payload, signal });
    } catch (e) {
      if (e.name === 'AbortError') throw e;
      throw new ApiError(0, null, 'The server cannot be reached. Is `mien serve` running?');
    }
    if (response.status === 304) return null;
    if (!response.ok) {
      let problem = null;
      try {
        problem = await response.json();
      } catch {
        // not JSON: the status says enough
      }
      throw new ApiError(response.status, problem, describeProblem(problem, response.status));
    }
    if (raw === 'response') return response;
    if (raw === 'arraybuffer') return response.arrayBuffer();
    if (raw === 'blob') return response.blob();
    if (raw === 'text') return response.text();
    if (response.status === 204) {
      await response.arrayBuffer(); // read to its (empty) end, so the request completes
      return null;
    }
    return response.json();
  }

  get(path, options) {
    return this.request('GET', path, options);
  }

  // Polls a job (an export, a speech form's) until it is done, calling onStatus with each state;
  // a failed job throws its problems in words.
  async waitForJob(id, onStatus = () => {}) {
    for (;;) {
      const status = await this.get(`/jobs/${id}`);
      onStatus(status);
      if (status.state === 'done') return status;
      if (status.state === 'failed')
        throw new Error(
          status.problems?.length ? describeProblem({ errors: status.problems }) : status.error || 'the job failed',
        );
      await new Promise((resolve) => setTimeout(resolve, 250));
    }
  }
}

// Server-sent events over fetch (EventSource cannot send the Authorization header). Reconnects
// after a drop until close() is called, sending the last event id as EventSource does, so a
// server (another replica, when the one it was on died) answers at once with what was missed.
export function openEvents(api, onEvent) {
  const controller = new AbortController();
  let closed = false;
  let lastId = null;
  const run = async () => {
    while (!closed) {
      try {
        const response = await api.request('GET', api.sessionPath('/events'), {
          raw: 'response',
          signal: controller.signal,
          headers: lastId === null ? {} : { 'Last-Event-ID': lastId },
        });
        const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
        let buffer = '';
        for (;;) {
          const { value, done } = await reader.read();
          if (done) break;
          buffer += value;
          let end;
          while ((end = buffer.indexOf('\n\n')) >= 0) {
            const block = buffer.slice(0, end);
            buffer = buffer.slice(end + 2);
            const event = { type: 'message', data: '' };
            for (const line of block.split('\n')) {
              if (line.startsWith('event:')) event.type = line.slice(6).trim();
              else if (line.startsWith('data:')) event.data += line.slice(5).trim();
              else if (line.startsWith('id:')) lastId = line.slice(3).trim();
            }
            if (event.data || event.type !== 'message') onEvent(event);
          }
        }
      } catch (e) {
        if (closed || e.name === 'AbortError') return;
        if (e instanceof ApiError && e.status >= 400 && e.status < 500) return; // session gone
      }
      if (!closed) await new Promise((resolve) => setTimeout(resolve, 1000));
    }
  };
  run();
  return {
    close() {
      closed = true;
      controller.abort();
    },
  };
}

// Saves a Blob as a download with the given file name.
export function download(blob, name) {
  const url = URL.createObjectURL(blob);
  const a = document.createElement('a');
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}
