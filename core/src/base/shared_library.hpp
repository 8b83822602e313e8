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
// Sanitizer builds (MIEN_LINK_LIBRARIES) link the libraries and fill the tables with the linked
// functions: GCC 12's LeakSanitizer crashes at exit in a process that dlopened a library with
// thread-local storage (core/CMakeLists.txt).
#pragma once

#include <dlfcn.h>

#include <string>

#include "mien/base/error.hpp"

namespace mien::base {

#define MIEN_LIBRARY_MEMBER(name) decltype(&::name) name = nullptr;
#define MIEN_LIBRARY_FIND(name) \
  if (!(table.name = reinterpret_cast<decltype(&::name)>(find(#name)))) return std::string(#name);
#define MIEN_LIBRARY_LINKED(name) table.name = &::name;

// A table type `Name` with one member per function of `LIST`, and how to fill it.
#define MIEN_LIBRARY_TABLE(Name, LIST)                                            \
  struct Name {                                                                   \
    LIST(MIEN_LIBRARY_MEMBER)                                                     \
    template <class Find>                                                         \
    static std::string fill(Name& table, Find find) { /* "" or what is missing */ \
      LIST(MIEN_LIBRARY_FIND)                                                     \
      return {};                                                                  \
    }                                                                             \
    static void fill_linked(Name& table) {                                        \
      (void)table;                                                                \
      LIST(MIEN_LIBRARY_LINKED)                                                   \
    }                                                                             \
  }

// The table of `soname`'s functions, loaded once per process (thread-safe) and kept loaded;
// an Error naming the library and what `needed_for` when it cannot be opened.
template <class Table>
const Result<const Table*>& load_library(const char* soname, const char* needed_for) {
  static const Result<const Table*> loaded = [&]() -> Result<const Table*> {
    static Table table;
#ifdef MIEN_LINK_LIBRARIES
    (void)soname;
    (void)needed_for;
    Table::fill_linked(table);
    return &table;
#else
    void* handle = ::dlopen(soname, RTLD_NOW | RTLD_LOCAL);
    if (!handle)
      return Error{std::string(needed_for) + " needs " + soname + ", which cannot be loaded: " + ::dlerror()};
    const std::string missing = Table::fill(table, [handle](const char* name) { return ::dlsym(handle, name); });
    if (!missing.empty()) return Error{std::string(soname) + " has no " + missing};
    return &table;
#endif
  }();
  return loaded;
}

}  // namespace mien::base
