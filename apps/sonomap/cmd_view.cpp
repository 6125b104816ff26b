// `sonomap view <dir>`: serves the web viewer (web/dist, built with `npm run build` in web/) and a
// map folder (map.glb + acoustics.json) on localhost over HTTP/1.1, prints the URL, and runs until
// SIGINT/SIGTERM. A small static file server on POSIX sockets: GET/HEAD only, one thread per
// connection, `Connection: close`, paths percent-decoded and confined to their root. One virtual
// file, /map-files.json, says which of the viewer's files the map folder has (so the viewer never
// requests a missing optional file such as simulation.json).

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <list>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "command.hpp"
#include "http_request.hpp"

namespace sonomap::app {
namespace {

namespace fs = std::filesystem;

struct ViewArgs {
  std::string map_dir;
  int port = 8080;
  std::string host = "127.0.0.1";
  std::string web_dir;
};

std::atomic<bool> g_stop{false};
extern "C" void onStopSignal(int /*signal*/) { g_stop.store(true); }

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string_view mimeType(const fs::path& path) {
  const std::string ext = lower(path.extension().string());
  if (ext == ".html" || ext == ".htm") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".glb") return "model/gltf-binary";
  if (ext == ".gltf") return "model/gltf+json";
  if (ext == ".ply") return "application/octet-stream";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".wasm") return "application/wasm";
  if (ext == ".txt" || ext == ".md") return "text/plain; charset=utf-8";
  return "application/octet-stream";
}

bool sendAll(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::send(fd, data, size, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

void sendResponse(int fd, int status, std::string_view reason, std::string_view content_type,
                  std::string_view body, bool head_only = false) {
  const std::string header = fmt::format(
      "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-cache\r\n"
      "X-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
      status, reason, content_type, body.size());
  if (!sendAll(fd, header.data(), header.size())) return;
  if (!head_only) sendAll(fd, body.data(), body.size());
}

void sendError(int fd, int status, std::string_view reason, bool head_only) {
  sendResponse(fd, status, reason, "text/plain; charset=utf-8",
               fmt::format("{} {}\n", status, reason), head_only);
}

struct Roots {
  fs::path web;  // canonical
  fs::path map;  // canonical
};

// `root` / segments, if it names a regular file that stays inside `root` after resolving
// symlinks; a directory means its index.html.
std::optional<fs::path> resolveFile(const fs::path& root, const std::vector<std::string>& segments,
                                    std::size_t first, bool& forbidden) {
  fs::path p = root;
  for (std::size_t i = first; i < segments.size(); ++i) p /= segments[i];
  std::error_code ec;
  if (fs::is_directory(p, ec)) p /= "index.html";
  const fs::path canonical = fs::weakly_canonical(p, ec);
  if (ec) return std::nullopt;
  const auto [root_end, unused] =
      std::mismatch(root.begin(), root.end(), canonical.begin(), canonical.end());
  (void)unused;
  if (root_end != root.end()) {
    forbidden = true;
    return std::nullopt;
  }
  if (!fs::is_regular_file(canonical, ec)) return std::nullopt;
  return canonical;
}

// The files the viewer reads from a map folder; /map-files.json lists those present.
constexpr std::array<std::string_view, 4> kViewerMapFiles = {"map.glb", "map.gltf",
                                                             "acoustics.json", "simulation.json"};

// {"files": [...]}: the entries of kViewerMapFiles that a GET of /map/<name> would serve.
std::string mapFilesJson(const fs::path& map_root) {
  std::string body = "{\"files\": [";
  bool first = true;
  for (const std::string_view name : kViewerMapFiles) {
    bool forbidden = false;
    if (!resolveFile(map_root, {std::string(name)}, 0, forbidden)) continue;
    body += fmt::format("{}\"{}\"", first ? "" : ", ", name);
    first = false;
  }
  body += "]}\n";
  return body;
}

/// Connections served at once; more wait in the listen backlog (each holds a thread and a
/// descriptor, and idle ones time out after 10 s).
constexpr std::size_t kMaxConnections = 128;

void handleConnection(int fd, const Roots& roots) {
  timeval timeout{10, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &timeout, sizeof timeout);
  std::string head;
  char chunk[4096];
  constexpr std::size_t kMaxHead = 16 * 1024;
  while (head.find("\r\n\r\n") == std::string::npos) {
    const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // closed, timed out (e.g. a browser's unused preconnect)
    head.append(chunk, static_cast<std::size_t>(n));
    if (head.size() > kMaxHead) {
      sendError(fd, 431, "Request Header Fields Too Large", false);
      return;
    }
  }
  const auto request = parseRequestLine(head);
  if (!request) {
    sendError(fd, 400, "Bad Request", false);
    return;
  }
  const bool head_only = request->method == "HEAD";
  if (request->method != "GET" && !head_only) {
    sendError(fd, 405, "Method Not Allowed", false);
    return;
  }
  const auto segments = sanitizePath(request->target);
  if (!segments) {
    sendError(fd, 403, "Forbidden", head_only);
    return;
  }
  if (segments->size() == 1 && (*segments)[0] == "map-files.json") {
    sendResponse(fd, 200, "OK", "application/json", mapFilesJson(roots.map), head_only);
    return;
  }
  bool forbidden = false;
  std::optional<fs::path> file;
  if (!segments->empty() && (*segments)[0] == "map") {
    file = resolveFile(roots.map, *segments, 1, forbidden);
  } else {
    file = resolveFile(roots.web, *segments, 0, forbidden);
  }
  if (!file) {
    if (forbidden) {
      sendError(fd, 403, "Forbidden", head_only);
    } else {
      sendError(fd, 404, "Not Found", head_only);
    }
    return;
  }
  std::ifstream in(*file, std::ios::binary);
  std::error_code ec;
  const auto size = fs::file_size(*file, ec);
  if (!in || ec) {
    sendError(fd, 500, "Internal Server Error", head_only);
    return;
  }
  const std::string header = fmt::format(
      "HTTP/1.1 200 OK\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-cache\r\n"
      "X-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
      mimeType(*file), size);
  if (!sendAll(fd, header.data(), header.size()) || head_only) return;
  std::vector<char> buffer(64 * 1024);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const auto n = static_cast<std::size_t>(in.gcount());
    if (n == 0 || !sendAll(fd, buffer.data(), n)) return;
  }
}

fs::path defaultWebDir() {
  if (const char* env = std::getenv("SONOMAP_WEB_DIR"); env != nullptr && *env != '\0') return env;
#ifdef SONOMAP_WEB_DIR
  return SONOMAP_WEB_DIR;
#else
  // The build passes the project's data folder; the viewer is built beside it in web/dist.
  return fs::path(SONOMAP_DATA_DIR).parent_path() / "web" / "dist";
#endif
}

Roots checkRoots(const ViewArgs& args) {
  std::error_code ec;
  const fs::path map_dir = args.map_dir;
  if (!fs::is_directory(map_dir, ec))
    fail(
        makeError("{}: not a directory (give the folder `sonomap demo -o` or `sonomap map -o` "
                  "wrote)",
                  map_dir.string()));
  const auto hint = [&] {
    return fmt::format(
        "the viewer needs map.glb (or map.gltf) and acoustics.json; write them with `sonomap "
        "acoustics {} --mesh {} --report {}`",
        (map_dir / "map.smap").string(), (map_dir / "map.glb").string(),
        (map_dir / "acoustics.json").string());
  };
  if (!fs::is_regular_file(map_dir / "map.glb", ec) &&
      !fs::is_regular_file(map_dir / "map.gltf", ec))
    fail(makeError("{}: no map.glb in the map folder ({})", map_dir.string(), hint()));
  if (!fs::is_regular_file(map_dir / "acoustics.json", ec))
    fail(makeError("{}: no acoustics.json in the map folder ({})", map_dir.string(), hint()));
  const fs::path web_dir = args.web_dir.empty() ? defaultWebDir() : fs::path(args.web_dir);
  if (!fs::is_regular_file(web_dir / "index.html", ec)) {
    fail(makeError(
        "{}: the web viewer is not built (no index.html); build it with `cd web && npm ci && npm "
        "run build` (scripts/setup does this when npm is installed), or pass --web-dir / set "
        "SONOMAP_WEB_DIR to a built viewer",
        web_dir.string()));
  }
  return {fs::canonical(web_dir, ec), fs::canonical(map_dir, ec)};
}

void runView(const ViewArgs& args) {
  if (args.port < 0 || args.port > 65535)
    fail(makeError("--port {} must be in [0, 65535] (0: any free port)", args.port));
  const Roots roots = checkRoots(args);

  in_addr address{};
  const std::string host = args.host == "localhost" ? "127.0.0.1" : args.host;
  if (::inet_pton(AF_INET, host.c_str(), &address) != 1)
    fail(makeError("--host '{}': not an IPv4 address (e.g. 127.0.0.1)", args.host));
  const int server = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (server < 0) fail(makeError("socket: {}", std::strerror(errno)));
  const int one = 1;
  ::setsockopt(server, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(static_cast<std::uint16_t>(args.port));
  sa.sin_addr = address;
  if (::bind(server, reinterpret_cast<const sockaddr*>(&sa), sizeof sa) != 0)
    fail(makeError("{}:{}: cannot listen: {} (--port 0 picks a free port)", host, args.port,
                   std::strerror(errno)));
  if (::listen(server, 64) != 0) fail(makeError("listen: {}", std::strerror(errno)));
  socklen_t len = sizeof sa;
  ::getsockname(server, reinterpret_cast<sockaddr*>(&sa), &len);
  const int port = ntohs(sa.sin_port);

  struct sigaction action {};
  action.sa_handler = onStopSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: poll() returns on the signal
  ::sigaction(SIGINT, &action, nullptr);
  ::sigaction(SIGTERM, &action, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  std::fprintf(stderr, "sonomap view: serving %s (viewer %s); Ctrl-C stops\n",
               roots.map.string().c_str(), roots.web.string().c_str());
  std::printf("http://%s:%d/\n", host.c_str(), port);
  std::fflush(stdout);

  // One thread per connection; finished ones are joined as new connections arrive, and on stop
  // every open connection is shut down (which ends a blocked recv) and its thread joined.
  struct Worker {
    int fd;
    std::thread thread;
    std::atomic<bool> done{false};
  };
  std::list<Worker> workers;
  const auto reap = [&workers](bool all) {
    for (auto it = workers.begin(); it != workers.end();) {
      if (all && !it->done.load()) ::shutdown(it->fd, SHUT_RDWR);
      if (all || it->done.load()) {
        it->thread.join();
        ::close(it->fd);
        it = workers.erase(it);
      } else {
        ++it;
      }
    }
  };
  // A descriptor held in reserve: when the process runs out (EMFILE), it is released to accept
  // and close the waiting connection, so that poll() does not report it ready forever (a busy
  // loop that never recovered).
  int reserve = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  while (!g_stop.load()) {
    reap(false);  // finished connections first: their descriptors are what a new one needs
    if (workers.size() >= kMaxConnections) {
      ::poll(nullptr, 0, 20);  // the backlog holds new connections until one finishes
      continue;
    }
    pollfd pfd{server, POLLIN, 0};
    const int ready = ::poll(&pfd, 1, 250);
    if (ready <= 0) continue;  // timeout or EINTR: check the stop flag
    const int client = ::accept4(server, nullptr, nullptr, SOCK_CLOEXEC);
    if (client < 0) {
      if ((errno == EMFILE || errno == ENFILE) && reserve >= 0) {
        ::close(reserve);
        const int dropped = ::accept4(server, nullptr, nullptr, SOCK_CLOEXEC);
        if (dropped >= 0) ::close(dropped);
        reserve = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
      }
      ::poll(nullptr, 0, 20);  // out of descriptors: give running connections time to finish
      continue;
    }
    Worker& w = workers.emplace_back();
    w.fd = client;
    w.thread = std::thread([&roots, &w] {
      handleConnection(w.fd, roots);
      ::shutdown(w.fd, SHUT_WR);
      w.done.store(true);
    });
  }
  ::close(server);
  if (reserve >= 0) ::close(reserve);
  reap(true);
  std::fprintf(stderr, "sonomap view: stopped\n");
}

}  // namespace

void registerViewCommand(CLI::App& app) {
  auto args = std::make_shared<ViewArgs>();
  CLI::App* cmd = app.add_subcommand(
      "view", "Serve the web viewer and a map folder (map.glb + acoustics.json) on localhost");
  cmd->add_option("dir", args->map_dir, "Map folder (from `sonomap demo -o` or `sonomap map -o`)")
      ->required();
  cmd->add_option("--port", args->port, "TCP port (0: any free port)")->capture_default_str();
  cmd->add_option("--host", args->host, "IPv4 address to listen on")->capture_default_str();
  cmd->add_option("--web-dir", args->web_dir,
                  "Built viewer (default: $SONOMAP_WEB_DIR, else the repository's web/dist)");
  cmd->callback([args] { runView(*args); });
}

}  // namespace sonomap::app
