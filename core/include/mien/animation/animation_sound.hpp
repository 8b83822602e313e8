// An animation's sound track, made from its speech clips.
#pragma once

#include "mien/animation/animation.hpp"
#include "mien/media/audio.hpp"
#include "mien/speech/speech.hpp"

namespace mien {

// The animation's sound: each speech clip's audio (espeak-ng's fitted to the clip, or the
// recording) from its start frame, silence elsewhere, from frame 0 to the animation's last
// frame (mien/animation/animation.hpp). The track has the highest sample rate of its clips; the others
// are resampled to it.
Result<SoundTrack> animation_sound(const Animation& animation, const Synthesizer& synthesize = synthesize_shared,
                                   const RecordedSound& recorded = {});

}  // namespace mien
