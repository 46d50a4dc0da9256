// Boost.Beast stays in this file: it is heavy to compile and none of its types cross the header.
#include "stages/navigate/server.hpp"

#include <optional>
#include <utility>  // before Asio: Boost 1.74's awaitable.hpp uses std::exchange without it

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <deque>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "stages/navigate/frame_message.hpp"
#include "stages/navigate/rate_limit.hpp"
#include "stages/navigate/web_assets.hpp"

namespace endoproto::navigate {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Message = std::shared_ptr<const std::string>;

// Frames a client may have unacknowledged: one being drawn, one on its way. More would queue in
// the browser, whose main thread falls behind before the network does, and add latency.
constexpr std::size_t kFramesInFlight = 2;

// The one message the server reads itself: exactly {"type":"ack","frame":N}, N a decimal uint32.
std::optional<std::uint32_t> parse_ack(std::string_view text) {
  constexpr std::string_view head = R"({"type":"ack","frame":)";
  if (text.size() > head.size() + 11 || !text.starts_with(head) || !text.ends_with('}')) return std::nullopt;
  const std::string_view digits = text.substr(head.size(), text.size() - head.size() - 1);
  if (digits.empty() || digits.size() > 10) return std::nullopt;
  std::uint64_t v = 0;
  for (char c : digits) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + static_cast<std::uint64_t>(c - '0');
  }
  if (v > 0xffffffffull) return std::nullopt;
  return static_cast<std::uint32_t>(v);
}

double monotonic_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

class WsClient;

struct ServerState {
  ServerBackend& backend;
  ServerOptions options;
  net::io_context io{1};
  tcp::acceptor acceptor{io};
  net::steady_timer state_timer{io};
  std::thread thread;
  std::atomic<bool> running{false};
  // Clients in the order they connected: the first controls. Touched on the I/O thread only.
  std::vector<std::shared_ptr<WsClient>> clients;
  std::atomic<int> client_count{0};
  // Clients that would take a frame now (none pending, fewer than kFramesInFlight unacknowledged):
  // the head camera renders only for them.
  std::atomic<int> ready_clients{0};
  mutable std::mutex counters_mutex;
  ServerCounters counters;

  ServerState(ServerBackend& b, const ServerOptions& o) : backend(b), options(o) {}
  void accept();
  void tick_state();
  void add(const std::shared_ptr<WsClient>& c);
  void remove(WsClient* c);
  bool controls(const WsClient* c) const { return !clients.empty() && clients.front().get() == c; }
  void count(long long ServerCounters::*field, long long n = 1) {
    std::lock_guard lock(counters_mutex);
    counters.*field += n;
  }
};

// One WebSocket client. Its writes go one at a time; what waits is one slot per kind (the newest
// state, the newest frame) and a short queue of notices, so nothing grows with a slow client.
class WsClient : public std::enable_shared_from_this<WsClient> {
 public:
  WsClient(ServerState& server, tcp::socket socket)
      : server_(server), ws_(std::move(socket)),
        rate_(server.options.messages_per_second, server.options.max_burst) {}

  void accept(http::request<http::string_body> request) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(server_.options.max_message_bytes);
    ws_.async_accept(request, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->server_.add(self);
      self->update_ready();
      self->read();
    });
  }

  void send_notice(std::string text) {
    if (notices_.size() >= 8) notices_.pop_front();
    notices_.push_back(std::make_shared<const std::string>(std::move(text)));
    write_next();
  }
  void send_state(const Message& m) {
    state_ = m;
    write_next();
  }
  void send_frame(const Message& m) {
    if (frame_) server_.count(&ServerCounters::frames_dropped);
    frame_ = m;
    write_next();
  }
  // {"type":"ack","frame":N}: the page has drawn (or passed over) frame N and every one before.
  // Returns false for an ack of a frame not in flight.
  bool acknowledge(std::uint32_t frame) {
    if (std::find(in_flight_.begin(), in_flight_.end(), frame) == in_flight_.end()) return false;
    while (!in_flight_.empty() && in_flight_.front() != frame) in_flight_.pop_front();
    in_flight_.pop_front();
    write_next();
    return true;
  }
  // Closes with a reason (1008: policy) once the write in flight, if any, is done.
  void close(std::string reason) {
    if (closing_) return;
    closing_ = true;
    close_reason_ = std::move(reason);
    server_.remove(this);
    write_next();
  }
  void shut() {
    if (closing_) return;
    closing_ = true;
    close_reason_ = "server stopping";
    policy_ = false;
    write_next();
  }

 private:
  void read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {  // closed by the client, timed out, reset, or over the size bound
        if (ec == websocket::error::message_too_big) {
          self->server_.count(&ServerCounters::closed_for_policy);
          self->close("message over " + std::to_string(self->server_.options.max_message_bytes) + " bytes");
        } else {
          self->server_.remove(self.get());
          self->closing_ = true;
          self->update_ready();
        }
        return;
      }
      self->on_message();
      if (!self->closing_) self->read();
    });
  }

  void on_message() {
    if (!ws_.got_text()) return policy_close("binary messages are not accepted");
    const std::string text = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    // Acks are bounded by the frames sent (an ack of a frame not in flight closes), not by the
    // rate: at --max-fps above 100 they would exceed it.
    if (const std::optional<std::uint32_t> ack = parse_ack(text)) {
      if (!acknowledge(*ack)) policy_close("ack: frame " + std::to_string(*ack) + " was not sent or was acknowledged");
      return;
    }
    if (!rate_.admit(monotonic_s()))
      return policy_close("more than " + std::to_string(static_cast<int>(server_.options.messages_per_second)) +
                          " messages per second");
    const ServerBackend::Verdict v = server_.backend.on_message(text, server_.controls(this));
    if (!v.close_reason.empty()) return policy_close(v.close_reason);
    if (v.refused)
      send_notice(R"({"type":"refused","reason":"another browser controls the endoscope: this one watches"})");
  }

  void policy_close(std::string reason) {
    server_.count(&ServerCounters::closed_for_policy);
    close(std::move(reason));
  }

  // Whether this client would take a frame now, kept in the server's count of such clients.
  void update_ready() {
    const bool r = !closing_ && !frame_ && in_flight_.size() < kFramesInFlight;
    if (r == ready_) return;
    ready_ = r;
    server_.ready_clients += r ? 1 : -1;
  }

  void write_next() {
    write_one();
    update_ready();
  }

  void write_one() {
    if (writing_ || closed_) return;
    if (closing_) {
      closed_ = true;
      websocket::close_reason r(policy_ ? websocket::close_code::policy_error : websocket::close_code::going_away,
                                close_reason_.substr(0, 120));
      ws_.async_close(r, [self = shared_from_this()](beast::error_code) {});
      return;
    }
    Message m;
    bool text = true;
    if (!notices_.empty()) {
      m = notices_.front();
      notices_.pop_front();
    } else if (state_) {
      m = std::move(state_);
      state_.reset();
    } else if (frame_ && in_flight_.size() < kFramesInFlight) {
      m = std::move(frame_);
      frame_.reset();
      text = false;
      if (const std::optional<FrameHeader> h = read_frame_header(*m)) in_flight_.push_back(h->frame);
    } else {
      return;
    }
    writing_ = true;
    ws_.text(text);
    ws_.async_write(net::buffer(*m), [self = shared_from_this(), m, text](beast::error_code ec, std::size_t) {
      self->writing_ = false;
      if (ec) {
        self->server_.remove(self.get());
        self->closing_ = self->closed_ = true;
        self->update_ready();
        return;
      }
      if (!text) self->server_.count(&ServerCounters::frames_sent);
      self->write_next();
    });
  }

  ServerState& server_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  RateLimit rate_;
  std::deque<Message> notices_;
  Message state_, frame_;
  std::deque<std::uint32_t> in_flight_;  // frames sent and not yet acknowledged, oldest first
  bool ready_ = false;                    // counted in server_.ready_clients
  bool writing_ = false, closing_ = false, closed_ = false, policy_ = true;
  std::string close_reason_;
};

namespace {

// One HTTP connection: serves the page, /info.json and /mesh.bin, or hands itself to a WsClient.
class HttpConnection : public std::enable_shared_from_this<HttpConnection> {
 public:
  HttpConnection(ServerState& server, tcp::socket socket) : server_(server), stream_(std::move(socket)) {}

  void read() {
    parser_.emplace();
    parser_->body_limit(4096);
    parser_->header_limit(8192);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, *parser_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return;  // closed, timed out or malformed: drop the connection
      self->handle(self->parser_->release());
    });
  }

 private:
  void handle(http::request<http::string_body> req) {
    if (websocket::is_upgrade(req)) {
      if (req.target() != "/ws") return reply(req, http::status::not_found, "text/plain", "no WebSocket here: /ws");
      stream_.expires_never();
      auto client = std::make_shared<WsClient>(server_, stream_.release_socket());
      client->accept(std::move(req));
      return;
    }
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return reply(req, http::status::method_not_allowed, "text/plain", "GET only");
    std::string target(req.target());
    if (const auto q = target.find('?'); q != std::string::npos) target.resize(q);
    if (target == "/info.json") return reply(req, http::status::ok, "application/json", server_.backend.info_json());
    if (target == "/mesh.bin") return reply(req, http::status::ok, "application/octet-stream", server_.backend.mesh_bytes());
    if (const WebAsset* a = find_web_asset(target))
      return reply(req, http::status::ok, std::string(a->content_type), std::string(a->body));
    reply(req, http::status::not_found, "text/plain", "not found: " + target);
  }

  void reply(const http::request<http::string_body>& req, http::status status, const std::string& type,
             std::string body) {
    auto res = std::make_shared<http::response<http::string_body>>(status, req.version());
    res->set(http::field::server, "endoproto-navigate");
    res->set(http::field::content_type, type);
    res->set(http::field::cache_control, "no-store");
    res->keep_alive(req.keep_alive());
    if (req.method() != http::verb::head) res->body() = std::move(body);
    res->prepare_payload();
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code ec, std::size_t) {
      if (ec || !res->keep_alive()) {
        beast::error_code ignored;
        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
        return;
      }
      self->read();
    });
  }

  ServerState& server_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

}  // namespace

void ServerState::accept() {
  acceptor.async_accept(net::make_strand(io), [this](beast::error_code ec, tcp::socket socket) {
    if (!running) return;
    if (!ec) {
      // Small messages (a state, a frame's last segment) must not wait for the peer's delayed
      // acknowledgement of the previous one (Nagle's algorithm: up to 40 ms on Linux).
      beast::error_code nodelay_ec;
      socket.set_option(tcp::no_delay(true), nodelay_ec);
      std::make_shared<HttpConnection>(*this, std::move(socket))->read();
    }
    accept();
  });
}

void ServerState::tick_state() {
  state_timer.expires_after(std::chrono::duration_cast<net::steady_timer::duration>(
      std::chrono::duration<double>(options.state_period_s)));
  state_timer.async_wait([this](beast::error_code ec) {
    if (ec || !running) return;
    if (!clients.empty()) {
      const Message m = std::make_shared<const std::string>(backend.state_json(static_cast<int>(clients.size())));
      for (auto& c : clients) c->send_state(m);
    }
    tick_state();
  });
}

void ServerState::add(const std::shared_ptr<WsClient>& c) {
  clients.push_back(c);
  client_count = static_cast<int>(clients.size());
  count(&ServerCounters::connections);
  c->send_notice(controls(c.get()) ? R"({"type":"role","role":"control"})" : R"({"type":"role","role":"watch"})");
}

void ServerState::remove(WsClient* c) {
  const bool was_controller = controls(c);
  std::erase_if(clients, [c](const std::shared_ptr<WsClient>& p) { return p.get() == c; });
  client_count = static_cast<int>(clients.size());
  if (was_controller && !clients.empty()) clients.front()->send_notice(R"({"type":"role","role":"control"})");
}

Server::Server(ServerBackend& backend, const ServerOptions& options)
    : impl_(std::make_unique<ServerState>(backend, options)) {
  beast::error_code ec;
  const net::ip::address address = net::ip::make_address(options.listen, ec);
  if (ec) throw std::invalid_argument("--listen: " + options.listen + " is not an IP address");
  const tcp::endpoint endpoint(address, options.port);
  impl_->acceptor.open(endpoint.protocol(), ec);
  if (!ec) impl_->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) impl_->acceptor.bind(endpoint, ec);
  if (!ec) impl_->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec)
    throw std::runtime_error("cannot listen on " + options.listen + ":" + std::to_string(options.port) + ": " +
                             ec.message());
}

Server::~Server() { stop(); }

std::uint16_t Server::port() const { return impl_->acceptor.local_endpoint().port(); }

void Server::start() {
  impl_->running = true;
  impl_->accept();
  impl_->tick_state();
  impl_->thread = std::thread([this] { impl_->io.run(); });
}

void Server::stop() {
  if (!impl_->thread.joinable()) return;
  net::post(impl_->io, [this] {
    impl_->running = false;
    beast::error_code ec;
    impl_->acceptor.close(ec);
    impl_->state_timer.cancel();
    for (auto& c : std::vector(impl_->clients)) c->shut();
    impl_->clients.clear();
    impl_->client_count = 0;
  });
  // Closing handshakes get a moment; then the loop is stopped whatever remains.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  impl_->io.stop();
  impl_->thread.join();
}

void Server::publish_frame(std::shared_ptr<const std::string> message) {
  net::post(impl_->io, [this, m = std::move(message)] {
    for (auto& c : impl_->clients) c->send_frame(m);
  });
}

int Server::client_count() const { return impl_->client_count; }

int Server::ready_client_count() const { return impl_->ready_clients; }

ServerCounters Server::counters() const {
  std::lock_guard lock(impl_->counters_mutex);
  return impl_->counters;
}

}  // namespace endoproto::navigate
