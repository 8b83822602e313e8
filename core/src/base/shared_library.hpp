// C libraries that only some commands need, opened the first time one of them is used instead
// of linked: each linked library is loaded, relocated and initialised on every start of `mien`,
// and Mesa's (libLLVM), libpq's (Kerberos, LDAP, GnuTLS), libespeak-ng's (PulseAudio),
// PocketSphinx's (LAPACK, BLAS, Fortran), libsndfile's (its codecs) and libarchive's (libxml2,
// ICU) were most of the start of the commands that never draw, query a database, speak,
// recognise or read sound, or write a tar (docs/performance.md, bench/startup).
//
// A library's functions are listed once in an X-macro and reached through a table:
//
//   #define MIEN_ESPEAK_FUNCTIONS(X) X(espeak_Initialize) X(espeak_Synth)
//   MIEN_LIBRARY_TABLE(EspeakApi, MIEN_ESPEAK_FUNCTIONS);
//   const Result<const EspeakApi*>& espeak = load_library<EspeakApi>("libespeak-ng.so.1", "speech");
//   (*espeak)->espeak_Synth(…);
//
// Sanitizer builds open them the same way (tests/sanitizer/lsan.supp names the libraries whose
// process-lifetime allocations are not leaks).
#pragma once

#include <dlfcn.h>

#include <string>

#include "mien/base/error.hpp"

namespace mien::base {

#define MIEN_LIBRARY_MEMBER(name) decltype(&::name) name = nullptr;
#define MIEN_LIBRARY_FIND(name) \
  if (!(table.name = reinterpret_cast<decltype(&::name)>(find(#name)))) return std::string(#name);

// A table type `Name` with one member per function of `LIST`, and how to fill it.
#define MIEN_LIBRARY_TABLE(Name, LIST)                                            \
  struct Name {                                                                   \
    LIST(MIEN_LIBRARY_MEMBER)                                                     \
    template <class Find>                                                         \
    static std::string fill(Name& table, Find find) { /* "" or what is missing */ \
      LIST(MIEN_LIBRARY_FIND)                                                     \
      return {};                                                                  \
    }                                                                             \
  }

// The table of `soname`'s functions, loaded once per process (thread-safe) and kept loaded;
// an Error naming the library and what `needed_for` when it cannot be opened. The answer is
// never destroyed: the destructors of other statics (the recogniser's decoder) call through
// the table at exit, after a function-local static made later would be gone.
template <class Table>
const Result<const Table*>& load_library(const char* soname, const char* needed_for) {
  static const Result<const Table*>* const loaded = new Result<const Table*>([&]() -> Result<const Table*> {
    static Table table;
    void* handle = ::dlopen(soname, RTLD_NOW | RTLD_LOCAL);
    // The messages are appended piece by piece: GCC 12 warns falsely (-Warray-bounds, its bug
    // 105651) on a chain of operator+ that starts from a short string.
    std::string message;
    if (!handle) {
      const char* why = ::dlerror();
      for (const char* piece : {needed_for, " needs ", soname, ", which cannot be loaded: ", why ? why : "?"})
        message += piece;
      return Error{message};
    }
    const std::string missing = Table::fill(table, [handle](const char* name) { return ::dlsym(handle, name); });
    if (!missing.empty()) return Error{message.append(soname).append(" has no ").append(missing)};
    return &table;
  }());
  return *loaded;
}

}  // namespace mien::base
