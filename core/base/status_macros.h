// Status propagation macros used across VICX modules.
//
// Abseil ships Status and StatusOr but not the RETURN_IF_ERROR / ASSIGN_OR_RETURN helpers, so
// every module boundary would otherwise repeat the same four lines. These two macros are the
// only ones we use.
#pragma once

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define VICX_CONCAT_INNER(a, b) a##b
#define VICX_CONCAT(a, b) VICX_CONCAT_INNER(a, b)

// Returns from the current function if `expr` (an absl::Status) is not OK.
#define VICX_RETURN_IF_ERROR(expr)               \
  do {                                           \
    ::absl::Status vicx_status_ = (expr);        \
    if (!vicx_status_.ok()) return vicx_status_; \
  } while (0)

// `lhs = value of expr` if `expr` (an absl::StatusOr<T>) is OK, else returns its status.
#define VICX_ASSIGN_OR_RETURN(lhs, expr) \
  VICX_ASSIGN_OR_RETURN_IMPL(VICX_CONCAT(vicx_statusor_, __LINE__), lhs, expr)
#define VICX_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                               \
  if (!tmp.ok()) return tmp.status();              \
  lhs = std::move(tmp).value()
