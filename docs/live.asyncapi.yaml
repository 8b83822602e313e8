asyncapi: 3.0.0
info:
  title: Mien live channel
  version: 1.0.0
  description: |
    One WebSocket per session, on the API's own origin and port: text arrives in pieces and is
    spoken clause by clause, or audio arrives in chunks and is lip-synced as it is heard; the
    face (parameter values, ARKit weights on request), the audio, and word and viseme events come
    back on one clock. docs/live.md explains it in prose; this
    document is checked by @asyncapi/parser in the test suite (tests/docs/live_asyncapi.test.mjs).

    Every message the server sends carries `t`, seconds on the stream's clock, which starts
    when the server sends `ready`. Text messages are JSON objects with a `type`; binary
    messages are audio chunks, both ways.
  license:
    name: GPL-3.0-or-later
    url: https://www.gnu.org/licenses/gpl-3.0.html
defaultContentType: application/json

servers:
  local:
    host: localhost:8080
    protocol: ws
    description: script/server on this machine. Behind TLS (the nginx profile, or an ingress of your own) use wss.

channels:
  live:
    address: /api/v1/sessions/{id}/live
    title: A session's live stream
    description: |
      Open with the WebSocket subprotocols `mien.live.v1` and `bearer.<token>` (browsers cannot
      set headers on a WebSocket), or with `Authorization: Bearer <token>`. A page may connect
      from the server's own origin or from the one `serve --cors-origin` names. The handshake is
      refused with an RFC 9457 problem: 400 (no `mien.live.v1` among the offered subprotocols),
      401 (no token), 403 (a wrong token, another site's page), 404 (no such session), 426 (a
      GET without `Upgrade: websocket`), 503 (`serve --max-live` streams are open; Retry-After).
      The server closes with 1000 after `ended`, 1001 when it stops, 1008 when the session is
      deleted or the client reads so slowly that 8 MiB wait for it, 1009 for a message over 1 MiB.
    parameters:
      id:
        description: The session's id.
    bindings:
      ws:
        bindingVersion: 0.1.0
        headers:
          type: object
          properties:
            Sec-WebSocket-Protocol:
              type: string
              description: "mien.live.v1, bearer.<token>"
            Authorization:
              type: string
              description: "Bearer <token> (clients that can set headers)"
    messages:
      configure:
        $ref: '#/components/messages/configure'
      text:
        $ref: '#/components/messages/text'
      flush:
        $ref: '#/components/messages/flush'
      interrupt:
        $ref: '#/components/messages/interrupt'
      end:
        $ref: '#/components/messages/end'
      timing:
        $ref: '#/components/messages/timing'
      audioIn:
        $ref: '#/components/messages/audioIn'
      ready:
        $ref: '#/components/messages/ready'
      configured:
        $ref: '#/components/messages/configured'
      utterance:
        $ref: '#/components/messages/utterance'
      speaking:
        $ref: '#/components/messages/speaking'
      word:
        $ref: '#/components/messages/word'
      viseme:
        $ref: '#/components/messages/viseme'
      frame:
        $ref: '#/components/messages/frame'
      audio:
        $ref: '#/components/messages/audio'
      vertices:
        $ref: '#/components/messages/vertices'
      listening:
        $ref: '#/components/messages/listening'
      heard:
        $ref: '#/components/messages/heard'
      idle:
        $ref: '#/components/messages/idle'
      interrupted:
        $ref: '#/components/messages/interrupted'
      recorded:
        $ref: '#/components/messages/recorded'
      error:
        $ref: '#/components/messages/error'
      ended:
        $ref: '#/components/messages/ended'

operations:
  sendToFace:
    action: receive
    channel:
      $ref: '#/channels/live'
    summary: What a client sends (the server receives).
    messages:
      - $ref: '#/channels/live/messages/configure'
      - $ref: '#/channels/live/messages/text'
      - $ref: '#/channels/live/messages/flush'
      - $ref: '#/channels/live/messages/interrupt'
      - $ref: '#/channels/live/messages/end'
      - $ref: '#/channels/live/messages/timing'
      - $ref: '#/channels/live/messages/audioIn'
  hearFromFace:
    action: send
    channel:
      $ref: '#/channels/live'
    summary: What the server sends.
    messages:
      - $ref: '#/channels/live/messages/ready'
      - $ref: '#/channels/live/messages/configured'
      - $ref: '#/channels/live/messages/utterance'
      - $ref: '#/channels/live/messages/speaking'
      - $ref: '#/channels/live/messages/word'
      - $ref: '#/channels/live/messages/viseme'
      - $ref: '#/channels/live/messages/frame'
      - $ref: '#/channels/live/messages/audio'
      - $ref: '#/channels/live/messages/vertices'
      - $ref: '#/channels/live/messages/listening'
      - $ref: '#/channels/live/messages/heard'
      - $ref: '#/channels/live/messages/idle'
      - $ref: '#/channels/live/messages/interrupted'
      - $ref: '#/channels/live/messages/recorded'
      - $ref: '#/channels/live/messages/error'
      - $ref: '#/channels/live/messages/ended'

components:
  schemas:
    time:
      type: number
      minimum: 0
      description: Seconds on the stream's clock (0 when `ready` was sent).
    behaviour:
      type: object
      additionalProperties: false
      description: "The speaker's face over what is said: brows, nods, gaze and blinks from each clause's prosody (docs/speech.md); the session's animation behaviour by default"
      properties:
        enabled: {type: boolean}
        amount: {type: number, minimum: 0, maximum: 2}
        seed: {type: integer, minimum: 0, maximum: 4294967295}
  messages:
    configure:
      summary: Voice, frame rate, outputs, recording and the speaker's behaviour; any field may be left out.
      payload:
        type: object
        additionalProperties: false
        required: [type]
        properties:
          type: {const: configure}
          voice: {type: string, maxLength: 64, description: "A voice as GET /api/v1/voices lists (en-us by default)"}
          rate: {type: number, minimum: 80, maximum: 450, description: Words per minute}
          pitch: {type: number, minimum: 0, maximum: 100}
          fps: {type: number, minimum: 1, maximum: 60, description: "Frames a second (30); only while nothing is spoken"}
          outputs:
            type: array
            minItems: 1
            items: {enum: [parameters, arkit, shapes, vertices]}
            description: What each frame carries (parameters by default)
          record: {type: boolean, description: "Keep what is spoken as the session's speech clips"}
          marks: {type: boolean, description: "Read [happy], [sad 0.5] and emoji in the text as expressions, unspoken (true by default); false speaks them as written"}
          behaviour: {$ref: '#/components/schemas/behaviour'}
    text:
      summary: A piece of text; speech starts as soon as a clause is complete.
      payload:
        type: object
        additionalProperties: false
        required: [type, text]
        properties:
          type: {const: text}
          text: {type: string, description: "At most 5 000 bytes wait in all"}
          flush: {type: boolean, description: Speak what has come even without a clause's end}
    flush:
      summary: Speak the text that has come, whether or not its clause is complete.
      payload:
        type: object
        additionalProperties: false
        required: [type]
        properties:
          type: {const: flush}
    interrupt:
      summary: "The listener spoke: stop now and drop everything queued."
      payload:
        type: object
        additionalProperties: false
        required: [type]
        properties:
          type: {const: interrupt}
    end:
      summary: Speak what is left, then close (ended, 1000).
      payload:
        type: object
        additionalProperties: false
        required: [type]
        properties:
          type: {const: end}
    timing:
      summary: Another TTS's timing of the audio it sends; it shapes the mouth instead of recognition.
      payload:
        type: object
        additionalProperties: false
        required: [type, cues]
        properties:
          type: {const: timing}
          cues:
            description: |
              A timing file as POST /sessions/{id}/speech takes in its `cues` part: Rhubarb's
              JSON, Azure viseme events, Oculus visemes, phonemes, words or ElevenLabs-style
              characters (JSON), or Rhubarb's TSV as a string.
            oneOf:
              - {type: object}
              - {type: array}
              - {type: string}
          at:
            type: number
            minimum: 0
            maximum: 3600
            description: Where the cues' 0 is on the audio's clock (default, the end of the audio received).
    audioIn:
      summary: A chunk of audio to lip-sync, from the client's own TTS or microphone.
      contentType: application/octet-stream
      payload:
        type: string
        format: binary
        description: |
          A binary message, little-endian: "PCM1" (16-bit signed mono samples, 8000 to 48000 Hz)
          or "OPUS" (one Opus packet, mono), the time of its first sample on the audio's own
          clock (float64), its rate (uint32; for Opus the rate it was encoded at), then the
          samples or the packet. Chunks follow one another; a gap is silence; t of 0 again, or
          a gap of more than 2 s, begins new speech.
    ready:
      summary: The stream is open; its clock starts now.
      payload:
        type: object
        required: [type, t, protocol, session, fps, sample_rate, parameters, limits]
        properties:
          type: {const: ready}
          t: {$ref: '#/components/schemas/time'}
          protocol: {const: mien.live.v1}
          session: {type: string}
          replica: {type: string, description: "The server that holds the stream (serve --replica)"}
          fps: {type: number}
          sample_rate: {type: integer, description: The audio chunks' rate (22 050)}
          parameters: {type: array, items: {type: string}, description: "The model's parameters, in order"}
          limits:
            type: object
            properties:
              message_bytes: {type: integer}
              queued_text_bytes: {type: integer}
              queued_clauses: {type: integer}
              queued_audio_seconds: {type: number}
          audio:
            type: object
            description: What audio in takes.
            properties:
              formats: {type: array, items: {type: string, enum: [PCM1, OPUS]}}
              sample_rates:
                type: object
                properties:
                  min: {type: integer}
                  max: {type: integer}
              delay: {type: number, description: Seconds from a sound's arrival to the frame that shows it}
    configured:
      summary: The settings now in force.
      payload:
        type: object
        required: [type, t, voice, rate, pitch, fps, outputs, record, marks, behaviour]
        properties:
          type: {const: configured}
          t: {$ref: '#/components/schemas/time'}
          voice: {type: string}
          rate: {type: number}
          pitch: {type: number}
          fps: {type: number}
          outputs: {type: array, items: {type: string}}
          record: {type: boolean}
          marks: {type: boolean}
          behaviour: {$ref: '#/components/schemas/behaviour'}
          vertex_bytes_per_second: {type: integer, description: "(40 + 9 × vertices) × fps when outputs has vertices, else 0"}
    utterance:
      summary: A clause synthesised and placed on the clock (sent as soon as it is).
      payload:
        type: object
        required: [type, id, text, start, end, words, expressions, unknown_marks]
        properties:
          type: {const: utterance}
          id: {type: string, description: "u1, u2, …"}
          text: {type: string, description: The clause as it was sent, marks and all}
          start: {$ref: '#/components/schemas/time'}
          end: {$ref: '#/components/schemas/time'}
          words:
            type: array
            items:
              type: object
              properties:
                text: {type: string}
                t: {$ref: '#/components/schemas/time'}
          expressions:
            type: array
            description: "What the text's marks chose (docs/speech.md, Feeling in the text); a [mark] reaches into the clauses after its own until the next mark or [neutral]"
            items:
              type: object
              required: [name, intensity, start, end]
              properties:
                name: {type: string}
                intensity: {type: number, minimum: 0, maximum: 1}
                start: {$ref: '#/components/schemas/time'}
                end: {$ref: '#/components/schemas/time'}
          unknown_marks:
            type: array
            description: Marks in the clause that chose nothing (none was spoken); at is the byte in text
            items:
              type: object
              required: [mark, at, reason]
              properties:
                mark: {type: string}
                at: {type: integer, minimum: 0}
                reason: {type: string}
    speaking:
      summary: Speech begins after silence.
      payload:
        type: object
        required: [type, t, utterance]
        properties:
          type: {const: speaking}
          t: {$ref: '#/components/schemas/time'}
          utterance: {type: string}
    word:
      summary: A word starts (sent when the clock reaches it).
      payload:
        type: object
        required: [type, t, text, utterance]
        properties:
          type: {const: word}
          t: {$ref: '#/components/schemas/time'}
          text: {type: string}
          utterance: {type: string}
    viseme:
      summary: A mouth shape starts (sent when the clock reaches it).
      payload:
        type: object
        required: [type, t, end, viseme, utterance]
        properties:
          type: {const: viseme}
          t: {$ref: '#/components/schemas/time'}
          end: {$ref: '#/components/schemas/time'}
          viseme: {enum: [sil, PP, FF, TH, DD, kk, CH, SS, nn, RR, aa, E, ih, oh, ou]}
          utterance: {type: string}
    frame:
      summary: The face at one instant, fps times a second, speaking or idle.
      payload:
        type: object
        required: [type, t]
        properties:
          type: {const: frame}
          t: {$ref: '#/components/schemas/time'}
          parameters:
            type: object
            additionalProperties: {type: number}
            description: Every parameter's value (outputs has parameters)
          arkit:
            type: object
            additionalProperties: {type: number, minimum: 0, maximum: 1}
            description: The 52 ARKit blendshape weights (outputs has arkit)
          shapes:
            type: object
            additionalProperties: {type: number}
            description: The model's own morph targets by name, with the weights its rig gives them (outputs has shapes)
          dropped_frames:
            type: integer
            description: Frames not sent so far because this client read too slowly
    audio:
      summary: A chunk of the speech's audio, sent up to 0.3 s ahead of the clock.
      contentType: application/octet-stream
      payload:
        type: string
        format: binary
        description: |
          A binary message, little-endian: the four bytes "PCM1", the stream time of its first
          sample (float64), the sample rate (uint32), then 16-bit signed mono samples. Chunks
          of one utterance follow one another without gaps.
    listening:
      summary: Audio began to arrive; its clock's 0 shows at `start` on the stream's clock.
      payload:
        type: object
        required: [type, t, utterance, start]
        properties:
          type: {const: listening}
          t: {$ref: '#/components/schemas/time'}
          utterance: {type: string, description: "a1, a2, …"}
          start: {$ref: '#/components/schemas/time'}
    heard:
      summary: The audio has ended (flush, end, a second without chunks, or an interrupt) and all of it is heard.
      payload:
        type: object
        required: [type, t, utterance, start, end, method, cut]
        properties:
          type: {const: heard}
          t: {$ref: '#/components/schemas/time'}
          utterance: {type: string}
          start: {$ref: '#/components/schemas/time'}
          end: {$ref: '#/components/schemas/time'}
          method: {type: string, description: "recognised, or the timing file's format"}
          cut: {type: boolean, description: An interrupt cut it}
    vertices:
      summary: A frame's face deformed on the server, quantised; after each frame when outputs has vertices.
      contentType: application/octet-stream
      payload:
        type: string
        format: binary
        description: |
          A binary message, little-endian: the four bytes "VTX1", the frame's stream time
          (float64), the vertex count n (uint32), the quantisation box's origin and step (three
          float32 each), then n positions as three uint16 each (origin + q × step) and n normals
          as three int8 each (q / 127): 40 + 9n bytes.
    idle:
      summary: Nothing is being said or waiting; idle life goes on in the frames.
      payload:
        type: object
        required: [type, t]
        properties:
          type: {const: idle}
          t: {$ref: '#/components/schemas/time'}
    interrupted:
      summary: "After interrupt: no more audio of what was said; drop what is buffered."
      payload:
        type: object
        required: [type, t]
        properties:
          type: {const: interrupted}
          t: {$ref: '#/components/schemas/time'}
    recorded:
      summary: An utterance kept as a speech clip of the session (record true).
      payload:
        type: object
        required: [type, t, utterance, clip]
        properties:
          type: {const: recorded}
          t: {$ref: '#/components/schemas/time'}
          utterance: {type: string}
          clip: {type: string}
    error:
      summary: A message (or a clause) that could not be taken; the stream goes on.
      payload:
        type: object
        required: [type, t, message, errors]
        properties:
          type: {const: error}
          t: {$ref: '#/components/schemas/time'}
          message: {type: string}
          errors:
            type: array
            items:
              type: object
              required: [pointer, message]
              properties:
                pointer: {type: string, description: "An RFC 6901 pointer into the message sent (\"\" for all of it)"}
                message: {type: string}
    ended:
      summary: "After end: everything has been said; the server closes with 1000."
      payload:
        type: object
        required: [type, t]
        properties:
          type: {const: ended}
          t: {$ref: '#/components/schemas/time'}
