#pragma once
// The exception hierarchy of the library. Library code never asserts or aborts:
// it runs inside Blender, and an abort would take the user's session down.
#include <stdexcept>
#include <string>

namespace paragraph {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The caller gave data the algorithms cannot accept (broken topology, NaN, bad indices).
class InvalidInputError : public Error {
 public:
  using Error::Error;
};

// A topological guarantee could not be established (should not happen on valid input).
class TopologyError : public Error {
 public:
  using Error::Error;
};

// A linear solve failed (singular or non-finite system).
class SolverError : public Error {
 public:
  using Error::Error;
};

// A file could not be read or written.
class IOError : public Error {
 public:
  using Error::Error;
};

}  // namespace paragraph
