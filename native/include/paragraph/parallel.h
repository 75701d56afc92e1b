#pragma once
// Work shared by the machine's two cores. Each helper starts one std::thread for the call (tens
// of microseconds), so they are for loops over thousands of items, not for small ones. An
// exception on either side is rethrown on the caller's thread once both sides have stopped, the
// first half's first, so a loop that throws on its first bad item reports the same item as it
// would on one thread.
#include <exception>
#include <thread>
#include <utility>

namespace paragraph {

// first() on this thread and second() on another, at the same time.
template <typename First, typename Second>
void run_both(First&& first, Second&& second) {
  std::exception_ptr failure[2];
  std::thread other([&]() {
    try {
      second();
    } catch (...) {
      failure[1] = std::current_exception();
    }
  });
  try {
    first();
  } catch (...) {
    failure[0] = std::current_exception();
  }
  other.join();
  for (const std::exception_ptr& f : failure)
    if (f) std::rethrow_exception(f);
}

// work(i, half) for every i in [begin, end): the first half of the range on this thread (half
// 0), the second on another (half 1), or all of it here when the range has fewer than
// 2 * min_items items. The items must not depend on each other; `half` picks per-thread scratch.
template <typename Work>
void for_each_in_halves(int begin, int end, Work&& work, int min_items = 2048) {
  if (end - begin < 2 * min_items) {
    for (int i = begin; i < end; ++i) work(i, 0);
    return;
  }
  const int middle = begin + (end - begin) / 2;
  run_both([&]() { for (int i = begin; i < middle; ++i) work(i, 0); },
           [&]() { for (int i = middle; i < end; ++i) work(i, 1); });
}

}  // namespace paragraph
