// The translation unit that builds the test programs' precompiled headers (tests/CMakeLists.txt,
// capture_test_pch and capture_test_pch_service): the headers themselves are listed there.
