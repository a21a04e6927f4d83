#pragma once
// SIGINT/SIGTERM handling for long jobs: the handler only sets a flag; the training loop finishes
// its current step, writes a checkpoint and returns. A second signal exits at once.
namespace ne {
void install_interrupt_handler();
bool interrupted();
void clear_interrupt();  // for tests
}  // namespace ne
