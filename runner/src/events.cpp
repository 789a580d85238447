#include "events.hpp"

#include <cstdio>
#include <string>

namespace vkvol {

void emit(const nlohmann::json& event) {
  std::string line = event.dump();
  std::fwrite(line.data(), 1, line.size(), stdout);
  std::fputc('\n', stdout);
  std::fflush(stdout);
}

double since_ms(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace vkvol
