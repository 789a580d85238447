// What a crash says before the process ends: under a data limit (RLIMIT_DATA, the memory limit
// the pipeline sets), a driver that uses an allocation the limit refused, unchecked, dies by
// SIGSEGV, or by SIGABRT when a thread's stack cannot be mapped, saying nothing of memory. The
// handler writes "vkvol-runner: crashed by signal N with VmData D kB of a data limit of L kB"
// (from /proc/self/status and getrlimit, at the moment of the crash) to stderr and lets the
// signal end the process as it would have, so the caller can tell a crash at the limit from any
// other by the numbers instead of by sampling the process from outside.
#pragma once

namespace vkvol {

// Installs the handler for SIGSEGV, SIGBUS, SIGILL, SIGFPE and SIGABRT (on an alternate stack).
void install_crash_report();

}  // namespace vkvol
