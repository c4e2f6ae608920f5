// CAPTURE_RELEASE_STAGE_ONLY(): the first line of a test that runs in the
// Release stage of scripts/test.sh but is skipped (visibly, GTEST_SKIP) in
// the ASan + UBSan stage. For the few tests whose time under the sanitizers
// is out of proportion to what the sanitizers add there (measured in a
// fresh-clone CI run, ASan seconds vs Release seconds):
//   Faults.CrashCampaignLosesAndDuplicatesNothing          134 s (server processes killed and restarted)
//   Hostile.PositionLimitReachedEndsFailedNamingTheJoint   119 s vs 3.5 s
//   PlanFit.APlanTooLongToCheckRunsUncheckedAndSaysSo       66 s
//   SpatialCapture.ServicerLseiCapturesWithActiveAccelerationBounds 40 s
// The code they drive runs under the sanitizers in the neighbouring tests
// of the same binaries (the other Faults, Hostile, PlanFit and SpatialCapture
// cases). CTest tests that are not GoogleTest cases use the label "nosan"
// instead (tests/CMakeLists.txt, scripts/test.sh).
#pragma once

#include <gtest/gtest.h>

// CAPTURE_UNDER_SANITIZERS: 1 in the ASan + UBSan build, whichever compiler (GCC defines
// __SANITIZE_ADDRESS__; clang before 16 says so only through __has_feature).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_UNDEFINED__)
#define CAPTURE_UNDER_SANITIZERS 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CAPTURE_UNDER_SANITIZERS 1
#endif
#endif
#ifndef CAPTURE_UNDER_SANITIZERS
#define CAPTURE_UNDER_SANITIZERS 0
#endif

#if CAPTURE_UNDER_SANITIZERS
#define CAPTURE_RELEASE_STAGE_ONLY() \
  GTEST_SKIP() << "Release stage only (tests/heavy.h): too slow under the sanitizers for what they add here"
#else
#define CAPTURE_RELEASE_STAGE_ONLY() \
  do {                               \
  } while (false)
#endif
