// Runs a client coroutine of a test to completion on its own io_context.
#pragma once

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/io_context.hpp>
#include <exception>

namespace lf::testing {

// `body(io)` run to completion on a fresh io_context, rethrowing its failure. Its connections'
// coroutines stop with the context.
template <class Body>
void run_client(Body&& body) {
  boost::asio::io_context io;
  std::exception_ptr failure;
  boost::asio::co_spawn(io, body(io), [&](std::exception_ptr e) {
    failure = e;
    io.stop();
  });
  io.run();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace lf::testing
