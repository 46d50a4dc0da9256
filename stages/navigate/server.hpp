// The HTTP and WebSocket server of endoproto-navigate (Boost.Beast on one I/O thread).
//
// HTTP GET serves the embedded page (web_assets.hpp) and the backend's /info.json and /mesh.bin;
// GET /ws upgrades to a WebSocket. Every WebSocket client gets, newest first and never queued:
//   - text: the latest state (ServerBackend::state_json, broadcast about 30 times a second),
//     and short notices of its own ({"type":"role",...}, {"type":"refused",...});
//   - binary: the latest head-camera frame (publish_frame), at most two unacknowledged: the
//     client answers each frame it has drawn or passed over with {"type":"ack","frame":N} (the
//     one message the server reads itself, before the backend; an ack of a frame not in flight
//     closes the connection). A client with two frames in flight gets the newest when it acks:
//     frames are dropped, not queued, in the network or in the browser, so a slow client sees
//     fresh frames and slows nobody else.
// The first client controls, later ones watch (their commands are refused, not applied); when the
// controller leaves, the longest-connected watcher takes over.
// Bounds per connection: a message over max_message_bytes, a binary message, more than
// messages_per_second on average (burst max_burst), or a message the backend rejects closes that
// connection with WebSocket code 1008 (policy) and the reason; no other client notices.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

namespace endoproto::navigate {

// What the server asks of the simulation behind it. Called on the server's I/O thread.
class ServerBackend {
 public:
  virtual ~ServerBackend() = default;
  // One text message from a client. `controls`: whether that client is the controller (only its
  // commands may be applied). Returns an empty string when the message was fine (applied, or
  // refused because the client watches: `refused` set), otherwise the reason to close the
  // connection (malformed, out of range).
  struct Verdict {
    std::string close_reason;  // non-empty: close the connection
    bool refused = false;      // a watcher's command, not applied
  };
  virtual Verdict on_message(std::string_view text, bool controls) = 0;
  virtual std::string state_json(int clients) = 0;  // the latest state, broadcast
  virtual std::string info_json() = 0;    // served as /info.json: design, sizes, threshold
  virtual const std::string& mesh_bytes() = 0;  // served as /mesh.bin (mesh_message.hpp)
};

struct ServerOptions {
  std::string listen = "127.0.0.1";
  std::uint16_t port = 0;              // 0: any free port
  std::size_t max_message_bytes = 4096;
  double messages_per_second = 100.0;
  double max_burst = 100.0;
  double state_period_s = 1.0 / 30.0;
};

struct ServerCounters {
  long long connections = 0;        // WebSocket clients accepted
  long long closed_for_policy = 0;  // closed for a bad or excessive message
  long long frames_sent = 0;
  long long frames_dropped = 0;     // replaced by a newer one before they could be sent
};

struct ServerState;  // server.cpp's

class Server {
 public:
  // Binds the port: std::invalid_argument for an address that is not one, std::runtime_error
  // naming the address when it cannot be bound (in use, not this machine's).
  Server(ServerBackend& backend, const ServerOptions& options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  std::uint16_t port() const;

  // Runs the I/O thread until stop(). Returns at once.
  void start();
  // Closes every connection and joins the I/O thread. Safe to call from any thread, twice.
  void stop();

  // Hands a frame message (frame_message.hpp) to every client; thread-safe, never blocks on a client.
  void publish_frame(std::shared_ptr<const std::string> message);

  ServerCounters counters() const;
  // WebSocket clients connected now. Thread-safe.
  int client_count() const;
  // Of them, those that would take a frame now (none waiting, fewer than two unacknowledged).
  int ready_client_count() const;

 private:
  std::unique_ptr<ServerState> impl_;
};

}  // namespace endoproto::navigate
