#include "common/signal.h"

#include <csignal>
#include <cstdlib>
#include <unistd.h>

namespace ne {
namespace {
volatile std::sig_atomic_t g_flag = 0;
extern "C" void on_signal(int sig) {
  if (g_flag) std::_Exit(128 + sig);
  g_flag = sig;
  const char msg[] = "\ninterrupted: finishing the current step and writing a checkpoint (again to abort)\n";
  (void)!::write(STDERR_FILENO, msg, sizeof msg - 1);
}
}  // namespace

void install_interrupt_handler() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}
bool interrupted() { return g_flag != 0; }
void clear_interrupt() { g_flag = 0; }
}  // namespace ne
