#pragma once
// Locating ../shared (real data and models) from tests. In CI (CI=true) a missing folder fails
// the test loudly; elsewhere the test is skipped with a message saying what is missing.

#include <filesystem>
#include <optional>
#include <string>

#include <gtest/gtest.h>

namespace sonomap::test {

/// The shared folder: $SONOMAP_SHARED if set, else <source>/../shared. nullopt if it is absent.
std::optional<std::filesystem::path> sharedDir();

/// A path inside the shared folder if it exists (e.g. "data/7scenes-redkitchen").
std::optional<std::filesystem::path> sharedPath(const std::string& relative);

/// True when running in CI (environment CI=true).
bool inCi();

/// The project's own data folder (material DB, label maps, manifests).
std::filesystem::path projectDataDir();

}  // namespace sonomap::test

/// Binds `var` to ../shared/<relative>, or fails (CI) / skips (elsewhere) the current test.
#define SONOMAP_REQUIRE_SHARED(var, relative)                                                    \
  const auto var##_optional = ::sonomap::test::sharedPath(relative);                             \
  if (!var##_optional) {                                                                         \
    if (::sonomap::test::inCi()) {                                                               \
      FAIL() << "../shared/" << (relative)                                                       \
             << " is missing; CI must have ../shared beside the repo";                           \
    } else {                                                                                     \
      GTEST_SKIP() << "../shared/" << (relative) << " not found (set SONOMAP_SHARED); skipping"; \
    }                                                                                            \
  }                                                                                              \
  const std::filesystem::path var = *var##_optional
