// Result<T>: the value of an operation that can fail for reasons outside the program
// (a bad file, a lost device), or the message that says what failed and where.
// Programmer errors (broken preconditions) are not Results: they throw LogicError.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace mrfs::core {

struct Error {
  std::string message;
};

// Thrown for broken preconditions (a stale entity id, an index out of range).
class LogicError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

#define MRFS_ASSERT(cond, msg)                                                                     \
  do {                                                                                             \
    if (!(cond))                                                                                   \
      throw ::mrfs::core::LogicError(std::string(__FILE__ ":") + std::to_string(__LINE__) + ": " + \
                                     (msg));                                                       \
  } while (0)

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : state_(std::move(value)) {}
  Result(Error error) : state_(std::move(error)) {}

  bool ok() const { return std::holds_alternative<T>(state_); }
  explicit operator bool() const { return ok(); }

  T& value() & {
    MRFS_ASSERT(ok(), "value() of a failed Result: " + error().message);
    return std::get<T>(state_);
  }
  const T& value() const& {
    MRFS_ASSERT(ok(), "value() of a failed Result: " + error().message);
    return std::get<T>(state_);
  }
  T&& value() && {
    MRFS_ASSERT(ok(), "value() of a failed Result: " + error().message);
    return std::get<T>(std::move(state_));
  }
  const Error& error() const {
    static const Error none{"(no error)"};
    return ok() ? none : std::get<Error>(state_);
  }

 private:
  std::variant<T, Error> state_;
};

// Result of an operation with no value.
struct Ok {};
using Status = Result<Ok>;
inline Status ok_status() {
  return Ok{};
}

inline Error make_error(std::string message) {
  return Error{std::move(message)};
}

}  // namespace mrfs::core
