#pragma once
// Error propagation for absl::Status / absl::StatusOr inside core (Triton/Envoy style).
// Bad input is reported as a Status, never as a crash; invariant violations may assert in debug.

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define TRYON_CONCAT_INNER_(a, b) a##b
#define TRYON_CONCAT_(a, b) TRYON_CONCAT_INNER_(a, b)

// Returns from the enclosing function when `expr` (an absl::Status) is not OK.
#define RETURN_IF_ERROR(expr)                      \
  do {                                             \
    ::absl::Status tryon_status_ = (expr);         \
    if (!tryon_status_.ok()) return tryon_status_; \
  } while (0)

// `ASSIGN_OR_RETURN(auto x, MakeX())`: unwraps a StatusOr or returns its error.
#define ASSIGN_OR_RETURN(lhs, expr) \
  ASSIGN_OR_RETURN_IMPL_(TRYON_CONCAT_(tryon_statusor_, __LINE__), lhs, expr)
#define ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                           \
  if (!tmp.ok()) return tmp.status();          \
  lhs = std::move(tmp).value()
