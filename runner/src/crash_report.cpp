#include "crash_report.hpp"

#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <cstddef>
#include <cstring>
#include <initializer_list>

namespace vkvol {

namespace {

// Everything below runs in a signal handler: only async-signal-safe calls (open, read, write,
// close, getrlimit's system call), no allocation, no stdio.

// Appends `text` to `out` (of `size`, at `used`).
void append(char* out, std::size_t size, std::size_t& used, const char* text) {
  while (*text != '\0' && used + 1 < size) out[used++] = *text++;
}

void append_number(char* out, std::size_t size, std::size_t& used, unsigned long long value) {
  char digits[24];
  int count = 0;
  do {
    digits[count++] = static_cast<char>('0' + value % 10);
    value /= 10;
  } while (value != 0 && count < 24);
  while (count > 0 && used + 1 < size) out[used++] = digits[--count];
}

// VmData of this process in kB from /proc/self/status; 0 when it cannot be read.
unsigned long long data_kb() {
  char status[8192];
  const int fd = ::open("/proc/self/status", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 0;
  std::size_t got = 0;
  while (got + 1 < sizeof status) {
    const ssize_t n = ::read(fd, status + got, sizeof status - 1 - got);
    if (n <= 0) break;
    got += static_cast<std::size_t>(n);
  }
  ::close(fd);
  status[got] = '\0';
  const char* line = std::strstr(status, "VmData:");
  if (line == nullptr) return 0;
  unsigned long long value = 0;
  for (const char* c = line + 7; *c != '\0' && *c != '\n'; ++c) {
    if (*c >= '0' && *c <= '9') value = value * 10 + static_cast<unsigned>(*c - '0');
  }
  return value;
}

void on_crash(int signal) {
  char text[256];
  std::size_t used = 0;
  append(text, sizeof text, used, "vkvol-runner: crashed by signal ");
  append_number(text, sizeof text, used, static_cast<unsigned long long>(signal));
  append(text, sizeof text, used, " with VmData ");
  append_number(text, sizeof text, used, data_kb());
  append(text, sizeof text, used, " kB");
  rlimit limit{};
  if (::getrlimit(RLIMIT_DATA, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
    append(text, sizeof text, used, " of a data limit of ");
    append_number(text, sizeof text, used, limit.rlim_cur / 1024);
    append(text, sizeof text, used, " kB");
  }
  append(text, sizeof text, used, "\n");
  (void)::write(STDERR_FILENO, text, used);
  // SA_RESETHAND restored the default action: the signal ends the process as it would have.
  ::raise(signal);
}

}  // namespace

void install_crash_report() {
  // A stack of its own for the main thread (sigaltstack is per thread): a thread whose stack
  // could not be grown has none left for a handler.
  static char alternate[64 * 1024];
  stack_t stack{};
  stack.ss_sp = alternate;
  stack.ss_size = sizeof alternate;
  ::sigaltstack(&stack, nullptr);
  struct sigaction action {};
  action.sa_handler = on_crash;
  action.sa_flags = SA_RESETHAND | SA_ONSTACK;
  sigemptyset(&action.sa_mask);
  for (int signal : {SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGABRT})
    ::sigaction(signal, &action, nullptr);
}

}  // namespace vkvol
