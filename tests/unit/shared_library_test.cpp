// base::load_library: a library's table is filled on first use, once, or says what is missing.
#include <stdlib.h>  // ::atoi and ::strlen, whose types the tables take
#include <string.h>

#include <string>

#include <gtest/gtest.h>

#include "base/shared_library.hpp"

// Declared for its type only: no library defines it.
extern "C" int mien_test_no_such_function(int);

namespace mien {
namespace {

#define MIEN_TEST_LIBC_FUNCTIONS(X) X(strlen) X(atoi)
MIEN_LIBRARY_TABLE(LibcApi, MIEN_TEST_LIBC_FUNCTIONS);
#define MIEN_TEST_ABSENT_FUNCTIONS(X) X(strlen)
MIEN_LIBRARY_TABLE(AbsentApi, MIEN_TEST_ABSENT_FUNCTIONS);
#define MIEN_TEST_LACKING_FUNCTIONS(X) X(strlen) X(mien_test_no_such_function)
MIEN_LIBRARY_TABLE(LackingApi, MIEN_TEST_LACKING_FUNCTIONS);

TEST(SharedLibrary, FillsItsTableOnceAndTheFunctionsWork) {
  const auto& first = base::load_library<LibcApi>("libc.so.6", "testing");
  ASSERT_TRUE(first.ok()) << first.error().message;
  EXPECT_EQ((*first)->strlen("mien"), 4u);
  EXPECT_EQ((*first)->atoi("81"), 81);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(&base::load_library<LibcApi>("libc.so.6", "testing"), &first);
}

TEST(SharedLibrary, ALibraryThatCannotBeOpenedIsAnErrorNamingItAndItsUse) {
  const auto& loaded = base::load_library<AbsentApi>("libmien-absent.so.9", "testing the absent");
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error().message.find("libmien-absent.so.9"), std::string::npos) << loaded.error().message;
  EXPECT_NE(loaded.error().message.find("testing the absent"), std::string::npos) << loaded.error().message;
  // The second call gives the same answer without trying again.
  EXPECT_FALSE((base::load_library<AbsentApi>("libmien-absent.so.9", "testing the absent")).ok());
}

TEST(SharedLibrary, AFunctionTheLibraryLacksIsAnErrorNamingIt) {
  const auto& loaded = base::load_library<LackingApi>("libc.so.6", "testing");
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error().message.find("libc.so.6"), std::string::npos) << loaded.error().message;
  EXPECT_NE(loaded.error().message.find("mien_test_no_such_function"), std::string::npos) << loaded.error().message;
}

}  // namespace
}  // namespace mien
