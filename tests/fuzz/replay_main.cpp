// A main() for the fuzz harnesses outside libFuzzer: `mien_fuzz_replay HARNESS CORPUS...` runs
// that harness's LLVMFuzzerTestOneInput once per file of the directories (or files) it is given.
// CI replays the committed corpus (tests/fuzz/corpus/<harness>/) as an ordinary test, under the
// sanitizers in the ASan build; script/fuzz links the same harnesses with libFuzzer to search
// for more. Every harness is in this one program, its entry points renamed to
// mien_fuzz_test_<harness> (tests/fuzz/CMakeLists.txt writes the table).
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string_view>
#include <vector>

extern "C" void MienFuzzShutdown();  // tests/fuzz/fuzz_support.hpp

namespace {
struct Harness {
  std::string_view name;
  int (*test_one_input)(const uint8_t* data, size_t size);
  int (*initialize)(int* argc, char*** argv);  // null unless the harness has one
};
#include "fuzz_harness_table.inc"

int usage(const char* program) {
  std::fprintf(stderr, "usage: %s HARNESS CORPUS_DIR_OR_FILE...\nharnesses:", program);
  for (const Harness& h : kHarnesses) std::fprintf(stderr, " %.*s", int(h.name.size()), h.name.data());
  std::fprintf(stderr, "\n");
  return 2;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) return usage(argv[0]);
  const Harness* harness = nullptr;
  for (const Harness& h : kHarnesses)
    if (h.name == argv[1]) harness = &h;
  if (!harness) {
    std::fprintf(stderr, "%s: no harness named '%s'\n", argv[0], argv[1]);
    return usage(argv[0]);
  }
  // The harness sees the arguments libFuzzer would give it: the program, then the inputs.
  argv[1] = argv[0];
  int harness_argc = argc - 1;
  char** harness_argv = argv + 1;
  if (harness->initialize) harness->initialize(&harness_argc, &harness_argv);

  std::vector<std::filesystem::path> inputs;
  for (int i = 1; i < harness_argc; ++i) {
    const std::filesystem::path path = harness_argv[i];
    if (std::filesystem::is_directory(path)) {
      for (const auto& entry : std::filesystem::recursive_directory_iterator(path))
        if (entry.is_regular_file()) inputs.push_back(entry.path());
    } else if (std::filesystem::is_regular_file(path)) {
      inputs.push_back(path);
    } else {
      std::fprintf(stderr, "%s: no file or directory '%s'\n", argv[0], harness_argv[i]);
      return 2;
    }
  }
  for (const auto& input : inputs) {
    std::ifstream in(input, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    harness->test_one_input(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  }
  MienFuzzShutdown();
  std::printf("%zu inputs replayed by %.*s\n", inputs.size(), int(harness->name.size()), harness->name.data());
  return inputs.empty() ? 1 : 0;  // an empty corpus replays nothing: a test that cannot fail
}
