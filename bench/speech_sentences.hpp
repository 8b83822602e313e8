// The speech benchmark's sentences (bench/recognition_bench.cpp), which the speaker's-face
// tests (tests/unit/behaviour_test.cpp) measure too: eight in English, four each in Italian and
// Finnish.
#pragma once

#include <array>

namespace mien::speech_sentences {

inline constexpr std::array<const char*, 8> kEnglish = {
    "Bob bought a big map of Paris, and we went home.",
    "The quick brown fox jumps over the lazy dog.",
    "Please call Stella and ask her to bring these things with her from the store.",
    "She sells sea shells by the sea shore, and the shells she sells are surely sea shells.",
    "Peter Piper picked a peck of pickled peppers; how many pickled peppers did he pick?",
    "We will meet at the old bridge tomorrow morning, just after the sun comes up.",
    "Thank you very much for your help with the move, I could not have done it alone.",
    "Would you like a cup of coffee, or maybe some tea with milk and honey?",
};
inline constexpr std::array<const char*, 4> kItalian = {
    "Il gatto mangia la mela rossa sotto il tavolo.",
    "Domani mattina andiamo al mercato a comprare il pane.",
    "La mia famiglia vive in una piccola casa vicino al mare.",
    "Puoi chiudere la finestra, per favore? Fa molto freddo.",
};
inline constexpr std::array<const char*, 4> kFinnish = {
    "Kissa istuu ikkunalla ja katsoo lintuja puussa.",
    "Huomenna menemme torille ostamaan leipää ja maitoa.",
    "Meidän perhe asuu pienessä talossa meren rannalla.",
    "Voisitko sulkea ikkunan? Täällä on todella kylmä.",
};

}  // namespace mien::speech_sentences
