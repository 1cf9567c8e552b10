// Internal to src/server: a read buffer for TcpSession's reads that saves a system call per
// request. Asio's epoll reactor (Boost 1.74 to 1.81) follows every completed read with a
// speculative one when the next read starts, which one request at a time ends in EAGAIN: two
// recvfrom calls per request where one carries data. A TCP read that fills less than its buffer
// took everything the socket held, so the next read may as well wait for the next edge of
// readiness, as nginx does. Reads into a DrainingBuffer tell the reactor so (its
// "done_and_exhausted", which Asio itself says only at the end of the stream): the next read is
// queued without a syscall and performed when epoll reports new data. Nothing is lost: data that
// arrives after the short read raises a new edge, which either performs the queued read or, when
// none is queued yet, lets the next one read speculatively as before.
//
// This specialises a class of Asio's detail namespace for a type of ours (allowed: the type is
// the program's); the static_assert below makes a Boost upgrade look at it again. With Asio's
// io_uring backend the reactor's operations are not used and reads are io_uring's own.
#pragma once

#include <boost/asio/buffer.hpp>
#include <boost/asio/detail/reactive_socket_recv_op.hpp>
#include <boost/version.hpp>

namespace lf::server {

// One buffer, as a mutable buffer sequence: async_read_some(DrainingBuffer{asio::buffer(...)}).
struct DrainingBuffer {
  using value_type = boost::asio::mutable_buffer;
  using const_iterator = const boost::asio::mutable_buffer*;
  boost::asio::mutable_buffer buffer;
  const_iterator begin() const { return &buffer; }
  const_iterator end() const { return &buffer + 1; }
};

}  // namespace lf::server

namespace boost::asio::detail {

static_assert(BOOST_VERSION >= 107400 && BOOST_VERSION <= 108100,
              "draining_read.h mirrors reactive_socket_recv_op_base of Boost 1.74-1.81: check it "
              "against this Boost's");

// Boost's reactive_socket_recv_op_base with one change: a short read is "exhausted".
template <>
class reactive_socket_recv_op_base<lf::server::DrainingBuffer> : public reactor_op {
 public:
  reactive_socket_recv_op_base(const boost::system::error_code& success_ec, socket_type socket,
                               socket_ops::state_type state,
                               const lf::server::DrainingBuffer& buffers,
                               socket_base::message_flags flags, func_type complete_func)
      : reactor_op(success_ec, &reactive_socket_recv_op_base::do_perform, complete_func),
        socket_(socket),
        state_(state),
        buffer_(buffers.buffer),
        flags_(flags) {}

  static status do_perform(reactor_op* base) {
    auto* o = static_cast<reactive_socket_recv_op_base*>(base);
    const bool stream = (o->state_ & socket_ops::stream_oriented) != 0;
    if (!socket_ops::non_blocking_recv1(o->socket_, o->buffer_.data(), o->buffer_.size(), o->flags_,
                                        stream, o->ec_, o->bytes_transferred_)) {
      return not_done;
    }
    // End of stream and errors included (no bytes): nothing more to read until the next edge.
    return stream && o->bytes_transferred_ < o->buffer_.size() ? done_and_exhausted : done;
  }

 private:
  socket_type socket_;
  socket_ops::state_type state_;
  boost::asio::mutable_buffer buffer_;
  socket_base::message_flags flags_;
};

}  // namespace boost::asio::detail
