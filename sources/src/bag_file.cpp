// The ROS bag 2.0 container, read and checked by dvio (bag_file.hpp).  Format
// (http://wiki.ros.org/Bags/Format/2.0): "#ROSBAG V2.0\n", then records, each
//   header_len (u32) | header: fields of field_len (u32) "name=value" | data_len (u32) | data
// with the op code in the header field "op": 0x03 bag header, 0x05 chunk (its data: connection
// and message data records, compressed), 0x04 index data (after each chunk: time and offset of a
// connection's messages in it), 0x07 connection, 0x06 chunk info (the index section at the end,
// at the bag header's index_pos: every connection, then one chunk info per chunk).
#include "bag_file.hpp"

#include <bzlib.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <roslz4/lz4s.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <optional>

#include "dvio/error.hpp"

namespace dvio::sources::bagfile {

namespace {

constexpr std::uint8_t kOpMessage = 0x02, kOpBagHeader = 0x03, kOpIndexData = 0x04, kOpChunk = 0x05,
                       kOpChunkInfo = 0x06, kOpConnection = 0x07;
const std::string kVersionLine = "#ROSBAG V2.0\n";
// No recorder writes chunks near this (rosbag record: 768 KiB); it bounds what a corrupted size
// field can make dvio allocate.
constexpr std::uint32_t kMaxChunkBytes = 1u << 30;
constexpr std::uint32_t kMaxHeaderBytes = 1u << 24;  // headers hold a few short fields

[[noreturn]] void bad(const std::string& path, const std::string& where, const std::string& what) {
  throw InputError(fmt::format("{}: not a readable ROS1 bag: {}, {}.", path, where, what));
}
std::string atByte(std::uint64_t b) { return fmt::format("at byte {}", b); }

std::uint32_t le32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}
std::uint64_t le64(const std::uint8_t* p) { return le32(p) | static_cast<std::uint64_t>(le32(p + 4)) << 32; }

/// A record's header fields, and where the record's parts lie (file bytes, or offsets in a chunk).
struct Record {
  std::map<std::string, std::string> fields;
  std::uint64_t data_pos = 0, end = 0;
  std::uint32_t data_len = 0;
  std::uint8_t op = 0;
  std::string where;  ///< "at byte N" / "in the chunk at byte N, at offset M of its data"

  const std::string& field(const std::string& path, const std::string& name) const {
    auto it = fields.find(name);
    if (it == fields.end()) bad(path, where, fmt::format("the record (op 0x{:02x}) has no field '{}'", op, name));
    return it->second;
  }
  const std::uint8_t* bytes(const std::string& path, const std::string& name, size_t n) const {
    const std::string& v = field(path, name);
    if (v.size() != n) bad(path, where, fmt::format("field '{}' is {} bytes long, not {}", name, v.size(), n));
    return reinterpret_cast<const std::uint8_t*>(v.data());
  }
  std::uint32_t u32(const std::string& path, const std::string& name) const { return le32(bytes(path, name, 4)); }
  std::uint64_t u64(const std::string& path, const std::string& name) const { return le64(bytes(path, name, 8)); }
  std::int64_t time(const std::string& path, const std::string& name) const {
    const std::uint8_t* p = bytes(path, name, 8);
    return static_cast<std::int64_t>(le32(p)) * 1000000000 + le32(p + 4);
  }
};

/// Parses `n` header bytes into fields; `op` must be present, one byte.
void parseFields(const std::string& path, const std::uint8_t* p, std::size_t n, Record& r, bool need_op = true) {
  std::size_t at = 0;
  while (at < n) {
    if (n - at < 4) bad(path, r.where, fmt::format("the record header ends inside a field length ({} bytes left)", n - at));
    const std::uint32_t len = le32(p + at);
    at += 4;
    if (len > n - at)
      bad(path, r.where, fmt::format("a header field of {} bytes overruns the record header ({} bytes left)", len, n - at));
    const char* f = reinterpret_cast<const char*>(p + at);
    const char* eq = static_cast<const char*>(std::memchr(f, '=', len));
    if (!eq) bad(path, r.where, "a header field has no '='");
    r.fields[std::string(f, eq)] = std::string(eq + 1, f + len);
    at += len;
  }
  if (!need_op) return;
  auto op = r.fields.find("op");
  if (op == r.fields.end() || op->second.size() != 1) bad(path, r.where, "the record header has no one-byte 'op' field");
  r.op = static_cast<std::uint8_t>(op->second[0]);
}

/// Parses the record at offset `at` of an in-memory buffer (a chunk's data); nullopt when it does
/// not fit (the caller says what that means).
std::optional<Record> recordIn(const std::string& path, const std::uint8_t* buf, std::size_t n, std::size_t at,
                               const std::string& where) {
  if (at > n || n - at < 4) return std::nullopt;
  const std::uint32_t hl = le32(buf + at);
  if (hl > n - at - 4 || n - at - 4 - hl < 4) return std::nullopt;
  Record r;
  r.where = where;
  parseFields(path, buf + at + 4, hl, r);
  r.data_len = le32(buf + at + 4 + hl);
  r.data_pos = at + 8 + hl;
  if (r.data_len > n - r.data_pos) return std::nullopt;
  r.end = r.data_pos + r.data_len;
  return r;
}

}  // namespace

class File {
 public:
  explicit File(const std::string& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    struct stat st {};
    if (fd_ < 0 || ::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      if (fd_ >= 0) ::close(fd_);
      throw InputError(path + ": no such bag file.");
    }
    size_ = static_cast<std::uint64_t>(st.st_size);
  }
  ~File() { ::close(fd_); }
  File(const File&) = delete;
  File& operator=(const File&) = delete;
  std::uint64_t size() const { return size_; }
  /// Reads n bytes at `at`; false when the file ends before.
  bool read(std::uint64_t at, std::size_t n, std::uint8_t* out) const {
    if (at > size_ || n > size_ - at) return false;
    std::size_t got = 0;
    while (got < n) {
      const ssize_t k = ::pread(fd_, out + got, n - got, static_cast<off_t>(at + got));
      if (k <= 0) return false;
      got += static_cast<std::size_t>(k);
    }
    return true;
  }
  /// The record at `at`, whose data must end by `limit`; nullopt when the file ends inside it
  /// (a cut-off bag), an error for a record that is malformed within the file.
  std::optional<Record> record(std::uint64_t at, std::uint64_t limit) const {
    std::uint8_t b4[4];
    if (!read(at, 4, b4)) return std::nullopt;
    const std::uint32_t hl = le32(b4);
    Record r;
    r.where = atByte(at);
    if (hl > kMaxHeaderBytes)
      bad(path_, r.where, fmt::format("a record header of {} bytes is longer than the 16 MiB dvio reads", hl));
    if (at + 4 + hl + 4 > size_) {
      if (at + 4 + hl + 4 <= limit) return std::nullopt;
      bad(path_, r.where, fmt::format("a record header of {} bytes overruns the file ({} bytes)", hl, size_));
    }
    std::vector<std::uint8_t> h(hl + 4);
    if (!read(at + 4, h.size(), h.data())) return std::nullopt;
    parseFields(path_, h.data(), hl, r);
    r.data_len = le32(h.data() + hl);
    r.data_pos = at + 8 + hl;
    r.end = r.data_pos + r.data_len;
    if (r.end > size_ && r.end <= limit) return std::nullopt;
    if (r.end > limit)
      bad(path_, r.where, fmt::format("a record of {} data bytes overruns {} (byte {})", r.data_len,
                                      limit == size_ ? "the file" : "the bag's index section", limit));
    return r;
  }
  std::vector<std::uint8_t> data(const Record& r) const {
    std::vector<std::uint8_t> d(r.data_len);
    if (!read(r.data_pos, d.size(), d.data())) bad(path_, r.where, "the record's data cannot be read");
    return d;
  }
  int fd() const { return fd_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
};

namespace {

void expectOp(const std::string& path, const Record& r, std::uint8_t op, const char* what) {
  if (r.op != op) bad(path, r.where, fmt::format("expected {} (op 0x{:02x}) but found op 0x{:02x}", what, op, r.op));
}

/// A connection record (op 0x07): the header's conn and topic, the data's type, md5sum and
/// message definition (a field block like a header's).
Connection readConnection(const std::string& path, const Record& r, const std::uint8_t* data) {
  Connection c;
  c.id = r.u32(path, "conn");
  c.topic = r.field(path, "topic");
  Record d;
  d.where = r.where + " (its connection header)";
  parseFields(path, data, r.data_len, d, false);
  c.type = d.field(path, "type");
  c.md5 = d.field(path, "md5sum");
  c.definition = d.field(path, "message_definition");
  return c;
}

Chunk readChunkHeader(const std::string& path, const Record& r) {
  Chunk c;
  c.pos = 0;
  c.data_pos = r.data_pos;
  c.data_len = r.data_len;
  c.compression = r.field(path, "compression");
  c.size = r.u32(path, "size");
  if (c.compression != "none" && c.compression != "bz2" && c.compression != "lz4")
    bad(path, r.where, fmt::format("the chunk's compression '{}' is not none, bz2 or lz4", c.compression));
  if (c.compression == "none" && c.size != c.data_len)
    bad(path, r.where, fmt::format("an uncompressed chunk of {} bytes says its size is {}", c.data_len, c.size));
  if (c.size > kMaxChunkBytes)
    bad(path, r.where, fmt::format("a chunk of {} bytes uncompressed is larger than the 1 GiB dvio reads", c.size));
  return c;
}

/// Decompresses chunk `c` into `out` (exactly c.size bytes, or an error naming the chunk).
void decompress(const std::string& path, const File& f, const Chunk& c, Buffer& out) {
  Buffer in(c.data_len);
  if (!f.read(c.data_pos, in.size(), in.data())) bad(path, atByte(c.pos), "the chunk's data cannot be read");
  if (c.compression == "none") {
    out.swap(in);
    return;
  }
  out.resize(c.size);
  unsigned int got = c.size;
  int rc = 0;
  if (c.compression == "bz2") {
    rc = BZ2_bzBuffToBuffDecompress(reinterpret_cast<char*>(out.data()), &got, reinterpret_cast<char*>(in.data()),
                                    c.data_len, 0, 0);
    rc = rc == BZ_OK ? 0 : rc;
  } else {
    rc = roslz4_buffToBuffDecompress(reinterpret_cast<char*>(in.data()), c.data_len,
                                     reinterpret_cast<char*>(out.data()), &got);
    rc = rc == ROSLZ4_OK ? 0 : rc;
  }
  if (rc != 0) bad(path, atByte(c.pos), fmt::format("the chunk's {} data does not decompress (code {})", c.compression, rc));
  if (got != c.size)
    bad(path, atByte(c.pos), fmt::format("the chunk decompresses to {} bytes, not the {} its header says", got, c.size));
}

struct Builder {
  const std::string& path;
  const File& file;
  BagIndex& idx;
  std::map<std::uint32_t, std::size_t> conn_at;  ///< connection id -> index in idx.connections

  void addConnection(const Connection& c, const std::string& where, bool allow_repeat) {
    if (conn_at.count(c.id)) {
      if (allow_repeat) return;  // a chunk repeats the connections it uses; the index lists each once
      bad(path, where, fmt::format("connection {} is listed twice", c.id));
    }
    conn_at[c.id] = idx.connections.size();
    idx.connections.push_back(c);
  }
  void addEntry(std::uint32_t conn, std::int64_t ns, std::uint32_t chunk, std::uint32_t offset) {
    const std::string& topic = idx.connections[conn_at.at(conn)].topic;
    if (ns == 0) {
      ++idx.invalid_time[topic];
      return;
    }
    idx.by_topic[topic].push_back(Entry{ns, chunk, offset});
  }
  void finish() {
    for (auto& [topic, v] : idx.by_topic)
      std::sort(v.begin(), v.end(), [](const Entry& a, const Entry& b) {
        return a.ns != b.ns ? a.ns < b.ns : a.chunk != b.chunk ? a.chunk < b.chunk : a.offset < b.offset;
      });
    // A topic whose every message was left out is still listed (with no messages).
    for (const Connection& c : idx.connections) idx.by_topic[c.topic];
  }
};

/// The index data records that follow chunk number `k` (one per connection of its chunk info).
void readChunkIndex(Builder& b, std::uint64_t at, std::uint64_t limit, std::uint32_t k,
                    const std::map<std::uint32_t, std::uint32_t>& counts) {
  const std::string& path = b.path;
  const Chunk& c = b.idx.chunks[k];
  for (std::size_t i = 0; i < counts.size(); ++i) {
    std::optional<Record> r = b.file.record(at, limit);
    if (!r) bad(path, atByte(at), "the file ends inside the chunk's index data");
    expectOp(path, *r, kOpIndexData, "the chunk's index data");
    if (r->u32(path, "ver") != 1) bad(path, r->where, "index data of a version other than 1");
    const std::uint32_t conn = r->u32(path, "conn"), n = r->u32(path, "count");
    auto want = counts.find(conn);
    if (want == counts.end() || want->second != n)
      bad(path, r->where,
          fmt::format("index data for {} messages of connection {}, which the chunk info lists with {}", n, conn,
                      want == counts.end() ? 0 : want->second));
    if (static_cast<std::uint64_t>(n) * 12 != r->data_len)
      bad(path, r->where, fmt::format("index data for {} messages holds {} bytes, not {}", n, r->data_len, 12ull * n));
    const std::vector<std::uint8_t> d = b.file.data(*r);
    for (std::uint32_t e = 0; e < n; ++e) {
      const std::uint8_t* p = d.data() + 12 * e;
      const std::uint32_t off = le32(p + 8);
      // The smallest message data record (header length, op, conn, time, data length) is 8 bytes
      // of lengths and 3 fields; an entry must at least leave room for the lengths.
      if (off > c.size || c.size - off < 8)
        bad(path, r->where,
            fmt::format("index entry {} of connection {} points at offset {}, outside its chunk's {} bytes (chunk at "
                        "byte {})",
                        e + 1, conn, off, c.size, c.pos));
      b.addEntry(conn, static_cast<std::int64_t>(le32(p)) * 1000000000 + le32(p + 4), k, off);
    }
    at = r->end;
  }
}

/// An intact bag: the index section's connections and chunk infos, each chunk's header and index.
/// False when the file ends inside the index section (a copy cut short there): the caller walks
/// the chunks instead.
bool readIndexed(Builder& b, std::uint64_t index_pos, std::uint32_t conn_count, std::uint32_t chunk_count) {
  const std::string& path = b.path;
  // A record of the index section that runs past the end of the file is a cut, not an error.
  const std::uint64_t size = UINT64_MAX;
  std::uint64_t at = index_pos;
  for (std::uint32_t i = 0; i < conn_count; ++i) {
    std::optional<Record> r = b.file.record(at, size);
    if (!r) return false;
    expectOp(path, *r, kOpConnection, "a connection record");
    const std::vector<std::uint8_t> d = b.file.data(*r);
    b.addConnection(readConnection(path, *r, d.data()), r->where, false);
    at = r->end;
  }
  for (std::uint32_t i = 0; i < chunk_count; ++i) {
    std::optional<Record> r = b.file.record(at, size);
    if (!r) return false;
    expectOp(path, *r, kOpChunkInfo, "a chunk info record");
    if (r->u32(path, "ver") != 1) bad(path, r->where, "a chunk info of a version other than 1");
    const std::uint64_t chunk_pos = r->u64(path, "chunk_pos");
    const std::uint32_t n = r->u32(path, "count");
    if (static_cast<std::uint64_t>(n) * 8 != r->data_len)
      bad(path, r->where, fmt::format("a chunk info for {} connections holds {} bytes, not {}", n, r->data_len, 8ull * n));
    const std::vector<std::uint8_t> d = b.file.data(*r);
    std::map<std::uint32_t, std::uint32_t> counts;
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::uint32_t conn = le32(d.data() + 8 * k);
      if (!b.conn_at.count(conn)) bad(path, r->where, fmt::format("the chunk info names connection {}, which the bag does not list", conn));
      counts[conn] += le32(d.data() + 8 * k + 4);
    }
    if (chunk_pos < kVersionLine.size() || chunk_pos >= index_pos)
      bad(path, r->where, fmt::format("a chunk info points at byte {}, outside the bag's chunks (bytes {} .. {})",
                                      chunk_pos, kVersionLine.size(), index_pos));
    std::optional<Record> ch = b.file.record(chunk_pos, index_pos);
    if (!ch) bad(path, atByte(chunk_pos), "the file ends inside a chunk");
    expectOp(path, *ch, kOpChunk, "a chunk (where a chunk info points)");
    Chunk c = readChunkHeader(path, *ch);
    c.pos = chunk_pos;
    b.idx.chunks.push_back(c);
    readChunkIndex(b, ch->end, index_pos, static_cast<std::uint32_t>(b.idx.chunks.size() - 1), counts);
    at = r->end;
  }
  return true;
}

/// The records of one decompressed chunk: connections and message data, as `rosbag reindex`
/// finds them in a bag without index.
void scanChunk(Builder& b, std::uint32_t k, const Buffer& d) {
  const Chunk& c = b.idx.chunks[k];
  for (std::size_t at = 0; at < d.size();) {
    const std::string where = fmt::format("in the chunk at byte {}, at offset {} of its data", c.pos, at);
    std::optional<Record> r = recordIn(b.path, d.data(), d.size(), at, where);
    if (!r) bad(b.path, where, "a record overruns the chunk");
    if (r->op == kOpConnection) {
      b.addConnection(readConnection(b.path, *r, d.data() + r->data_pos), where, true);
    } else if (r->op == kOpMessage) {
      const std::uint32_t conn = r->u32(b.path, "conn");
      if (!b.conn_at.count(conn)) bad(b.path, where, fmt::format("a message of connection {}, which no record before it defines", conn));
      b.addEntry(conn, r->time(b.path, "time"), k, static_cast<std::uint32_t>(at));
    } else {
      bad(b.path, where, fmt::format("a record of op 0x{:02x} inside a chunk", r->op));
    }
    at = r->end;
  }
}

/// A bag without index: every chunk from the start, up to the last one the file holds whole.
void readUnindexed(Builder& b, std::uint64_t first) {
  const std::uint64_t size = b.file.size();
  std::uint64_t at = first, complete = first;
  Buffer d;
  while (at < size) {
    std::optional<Record> r = b.file.record(at, UINT64_MAX);
    if (!r) break;  // cut off inside this record: what follows is lost
    // rosbag record writes a chunk's header with sizes 0 and fills them in when the chunk is
    // complete: such a chunk was being written when the recording stopped (rosbag reindex stops there too).
    if (r->op == kOpChunk && r->data_len == 0) break;
    if (r->op == kOpChunk) {
      Chunk c = readChunkHeader(b.path, *r);
      c.pos = at;
      b.idx.chunks.push_back(c);
      decompress(b.path, b.file, c, d);
      scanChunk(b, static_cast<std::uint32_t>(b.idx.chunks.size() - 1), d);
    } else if (r->op != kOpIndexData && r->op != kOpConnection && r->op != kOpChunkInfo) {
      bad(b.path, r->where, fmt::format("a record of op 0x{:02x} among the chunks", r->op));
    }
    at = complete = r->end;
  }
  b.idx.recovery.file_bytes = size;
  b.idx.recovery.read_bytes = complete;
  b.idx.recovery.chunks = b.idx.chunks.size();
}

}  // namespace

std::shared_ptr<const BagIndex> readIndex(const std::string& path) {
  File file(path);
  auto idx = std::make_shared<BagIndex>();
  idx->path = path;
  idx->file_bytes = file.size();
  std::string version(kVersionLine.size(), '\0');
  if (!file.read(0, version.size(), reinterpret_cast<std::uint8_t*>(version.data())) || version != kVersionLine) {
    const std::string head = version.substr(0, version.find('\n'));
    if (head.rfind("#ROSBAG V", 0) == 0)
      bad(path, atByte(0), fmt::format("its version line is '{}'; dvio reads version 2.0", head));
    bad(path, atByte(0), "it does not start with '#ROSBAG V2.0'");
  }
  std::optional<Record> h = file.record(kVersionLine.size(), file.size());
  if (!h) bad(path, atByte(kVersionLine.size()), "the file ends inside the bag header");
  expectOp(path, *h, kOpBagHeader, "the bag header");
  const std::uint64_t index_pos = h->u64(path, "index_pos");
  const std::uint32_t conn_count = h->u32(path, "conn_count"), chunk_count = h->u32(path, "chunk_count");
  Builder b{path, file, *idx, {}};
  // rosbag record writes index_pos 0 until it closes the bag; a copy cut short points past its end.
  if (index_pos == 0 || index_pos >= file.size()) {
    idx->indexed = false;
    idx->recovery.why = index_pos == 0 ? "it was not closed by its recorder: index position 0"
                                       : fmt::format("its index at byte {} lies beyond the file's {} bytes", index_pos,
                                                     file.size());
    readUnindexed(b, h->end);
  } else {
    if (index_pos < h->end)
      bad(path, h->where, fmt::format("the index position {} lies inside the bag header", index_pos));
    if (!readIndexed(b, index_pos, conn_count, chunk_count)) {
      // Start again from the chunks, as for a bag without index.
      *idx = BagIndex{};
      idx->path = path;
      idx->file_bytes = file.size();
      idx->indexed = false;
      idx->recovery.why = fmt::format("the file ends inside its index, which starts at byte {}", index_pos);
      Builder again{path, file, *idx, {}};
      readUnindexed(again, h->end);
      again.finish();
      return idx;
    }
  }
  b.finish();
  return idx;
}

// ------------------------------------------------------------------ TopicCursor
TopicCursor::TopicCursor(std::shared_ptr<const BagIndex> index, const std::string& topic) : index_(std::move(index)) {
  auto it = index_->by_topic.find(topic);
  static const std::vector<Entry> none;
  entries_ = it == index_->by_topic.end() ? &none : &it->second;
  file_ = std::make_unique<File>(index_->path);
}

TopicCursor::~TopicCursor() = default;

void TopicCursor::load(std::uint32_t chunk) {
  if (loaded_ == chunk) return;
  buf_ = index_->cache->find(chunk);
  if (!buf_) {
    auto b = std::make_shared<Buffer>();
    decompress(index_->path, *file_, index_->chunks.at(chunk), *b);
    buf_ = b;
    index_->cache->put(chunk, buf_);
  }
  loaded_ = chunk;
}

std::shared_ptr<const Buffer> ChunkCache::find(std::uint32_t chunk) {
  std::lock_guard<std::mutex> lk(m_);
  for (const auto& [k, b] : recent_)
    if (k == chunk) return b;
  return nullptr;
}

void ChunkCache::put(std::uint32_t chunk, std::shared_ptr<const Buffer> data) {
  std::lock_guard<std::mutex> lk(m_);
  for (const auto& [k, b] : recent_)
    if (k == chunk) return;  // another reader decompressed it meanwhile
  recent_.emplace_back(chunk, std::move(data));
  if (recent_.size() > kChunks) recent_.pop_front();
}

bool TopicCursor::next(const std::uint8_t*& data, std::size_t& size, std::int64_t& ns) {
  if (i_ >= entries_->size()) return false;
  const Entry& e = (*entries_)[i_++];
  load(e.chunk);
  const Chunk& c = index_->chunks[e.chunk];
  const std::string where = fmt::format("in the chunk at byte {}, at offset {} of its data", c.pos, e.offset);
  const Buffer& buf = *buf_;
  std::optional<Record> r = recordIn(index_->path, buf.data(), buf.size(), e.offset, where);
  if (!r) bad(index_->path, where, "an index entry points at a record that overruns its chunk");
  if (r->op != kOpMessage)
    bad(index_->path, where, fmt::format("an index entry points at a record of op 0x{:02x}, not a message", r->op));
  data = buf.data() + r->data_pos;
  size = r->data_len;
  ns = e.ns;
  return true;
}

}  // namespace dvio::sources::bagfile
