// Shared helper of the simulator tests: an Env for a task, failing the test on error.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "sim/env.h"

namespace vicx::sim {

inline std::unique_ptr<Env> MakeEnv(const std::string& task,
                                    Embodiment e = Embodiment::kCanonical) {
  EnvOptions o;
  o.task = task;
  o.embodiment = e;
  auto env = Env::Create(o);
  EXPECT_TRUE(env.ok()) << task << ": " << env.status();
  return env.ok() ? std::move(env).value() : nullptr;
}

}  // namespace vicx::sim
