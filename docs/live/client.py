#!/usr/bin/env python3
"""An example client of Mien's live channel (docs/live.md), in Python with `websockets`
(Debian: python3-websockets; elsewhere: pip install websockets).

Creates a session (or uses yours), sends text a few words at a time as a language model would,
prints what comes back, and writes the speech it hears to a WAV file. With --audio, it sends a
WAV file's audio instead, in 20 ms chunks at the pace a microphone would, and the face lip-syncs
it as it is heard.

    python3 docs/live/client.py --text "Hello there. How are you?" --wav hello.wav
    python3 docs/live/client.py --session ID --token=TOKEN --text "..." --interrupt-after 1.5
    (--token=TOKEN with the "=": a token may begin with "-")
    python3 docs/live/client.py --audio speech.wav
"""
import argparse
import asyncio
import json
import struct
import sys
import time
import urllib.request
import wave

import websockets


def create_session(url):
    request = urllib.request.Request(url + "/api/v1/sessions", data=b"{}", method="POST",
                                     headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(request) as answer:
        body = json.load(answer)
    return body["id"], body["token"]


async def talk(options):
    if options.session:
        session, token = options.session, options.token
    else:
        session, token = create_session(options.url)
    address = options.url.replace("http", "ws", 1) + f"/api/v1/sessions/{session}/live"
    audio, rate, frames = [], 22050, 0
    jaw = [float("inf"), float("-inf")]
    # Browsers cannot set headers on a WebSocket: the token goes as a second subprotocol (a
    # client like this one could send Authorization: Bearer instead).
    async with websockets.connect(address, subprotocols=["mien.live.v1", "bearer." + token],
                                  max_size=2**22) as socket:

        async def send_audio():
            # A chunk: "PCM1", float64 time on the audio's clock, uint32 rate, int16 samples.
            with wave.open(options.audio) as recording:
                if recording.getnchannels() != 1 or recording.getsampwidth() != 2:
                    raise SystemExit(f"{options.audio}: a mono 16-bit WAV, please")
                rate_in = recording.getframerate()
                pcm = recording.readframes(recording.getnframes())
            step = rate_in // 50  # 20 ms
            began = time.monotonic()
            for first in range(0, len(pcm) // 2, step):
                header = b"PCM1" + struct.pack("<dI", first / rate_in, rate_in)
                await socket.send(header + pcm[first * 2:(first + step) * 2])
                await asyncio.sleep(max(0.0, began + (first + step) / rate_in - time.monotonic()))

        async def send():
            await socket.send(json.dumps({"type": "configure", "record": options.record}))
            if options.audio:
                await send_audio()
                await socket.send(json.dumps({"type": "end"}))
                return
            words = options.text.split(" ")
            for i in range(0, len(words), 2):  # two words at a time, like a model's tokens
                await socket.send(json.dumps({"type": "text", "text": " ".join(words[i:i + 2]) + " "}))
                await asyncio.sleep(0.03)
            if options.interrupt_after is not None:
                await asyncio.sleep(options.interrupt_after)
                await socket.send(json.dumps({"type": "interrupt"}))
                await asyncio.sleep(0.3)
            await socket.send(json.dumps({"type": "end"}))

        sender = asyncio.create_task(send())
        async for message in socket:
            if isinstance(message, bytes):
                # An audio chunk: "PCM1", float64 time, uint32 rate, int16 samples (little-endian).
                _, rate = struct.unpack_from("<dI", message, 4)
                audio.append(message[16:])
                continue
            event = json.loads(message)
            kind = event["type"]
            if kind == "frame":
                frames += 1
                value = event.get("parameters", {}).get("jawangle")
                if value is not None:
                    jaw = [min(jaw[0], value), max(jaw[1], value)]
            elif kind == "word":
                print(f'{event["t"]:.3f}  word      {event["text"]}')
            elif kind == "utterance":
                print(f'{event["start"]:.3f}  utterance {event["id"]} "{event["text"]}" until {event["end"]:.3f}')
            elif kind in ("listening", "heard"):
                print(f'{event["t"]:.3f}  {kind:9} {event["utterance"]} from {event["start"]:.3f}')
            elif kind == "error":
                print(f'{event["t"]:.3f}  error     {event["message"]}', file=sys.stderr)
            elif kind != "viseme":
                print(f'{event.get("t", 0):.3f}  {kind}')
        await sender
        code = socket.close_code
    samples = sum(len(chunk) for chunk in audio) // 2
    print(f"closed {code}: {frames} frames, {samples / rate:.2f} s of audio, jaw {jaw[0]:.1f}..{jaw[1]:.1f}")
    if options.wav:
        with wave.open(options.wav, "wb") as out:
            out.setnchannels(1)
            out.setsampwidth(2)
            out.setframerate(rate)
            out.writeframes(b"".join(audio))
    return 0 if code == 1000 else 1


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--url", default="http://localhost:8080")
    parser.add_argument("--session")
    parser.add_argument("--token")
    parser.add_argument("--text", default="Hello there. How are you today?")
    parser.add_argument("--wav")
    parser.add_argument("--audio", help="a mono 16-bit WAV to lip-sync, sent as a microphone would")
    parser.add_argument("--record", action="store_true")
    parser.add_argument("--interrupt-after", type=float)
    sys.exit(asyncio.run(talk(parser.parse_args())))


if __name__ == "__main__":
    main()
