#pragma once
#include <chrono>
#include <cstdio>
struct TraceTmp { std::chrono::steady_clock::time_point t = std::chrono::steady_clock::now(); void operator()(const char* w) { auto n = std::chrono::steady_clock::now(); std::fprintf(stderr, "TRACE %-28s %8.1f ms\n", w, std::chrono::duration<double, std::milli>(n - t).count()); t = n; } };
