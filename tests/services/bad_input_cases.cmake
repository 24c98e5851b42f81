# Bad input cases; see tests/services/CMakeLists.txt for ertvr_bad_input().
