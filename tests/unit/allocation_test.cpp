// Deformation allocates nothing in steady state. Its own executable: replacing the global
// operator new here must not reach the GL driver's allocations (which the sanitizer build
// would then report as mismatched).
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "mien/model/deform.hpp"
#include "mien/model/parameters.hpp"
#include "unit/test_support.hpp"

// GCC cannot see that this file's operator new is malloc; its mismatch warning is wrong here.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {
thread_local bool counting = false;
thread_local size_t allocations = 0;
}  // namespace

void* operator new(size_t size) {
  if (counting) ++allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](size_t size) {
  return operator new(size);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, size_t) noexcept {
  std::free(p);
}
// The nothrow forms too (std::stable_sort's temporary buffer uses them), so that every
// allocation in this program pairs with the free() above.
void* operator new(size_t size, const std::nothrow_t&) noexcept {
  if (counting) ++allocations;
  return std::malloc(size ? size : 1);
}
void* operator new[](size_t size, const std::nothrow_t& tag) noexcept {
  return operator new(size, tag);
}
void operator delete(void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}

namespace mien {
namespace {

TEST(Deform, SteadyStateAllocatesNothing) {
  const FaceModel& model = *test::default_model();
  std::vector<glm::vec3> positions(model.vertex_count()), normals(model.vertex_count());
  const ParameterValues values = test::with(model, {{"smile", 0.5}, {"jawangle", 12}, {"yangle", 20}, {"eyelid", 0.4}});
  DeformScratch scratch;
  ASSERT_TRUE(deform_into(model, values, positions, normals, scratch).ok());
  allocations = 0;
  counting = true;
  const Status status = deform_into(model, values, positions, normals, scratch);
  counting = false;
  EXPECT_TRUE(status.ok());
  EXPECT_EQ(allocations, 0u);
  // The counter works: a vector allocates.
  counting = true;
  std::vector<int> probe(10);
  counting = false;
  EXPECT_EQ(allocations, 1u);
}

}  // namespace
}  // namespace mien
