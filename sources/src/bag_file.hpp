// The ROS bag 2.0 container read by dvio itself (issue 24): the version line, the bag header, the
// chunks with their index data records, the connection and chunk info records of the index.
// Debian's rosbag_storage trusts every offset and length it reads (an index entry outside its
// chunk is a SEGV in Bag::readHeaderFromBuffer) and cannot read a bag without its index, so
// reading goes through here: every record's header and data length, every chunk and every index
// entry is checked against the file before it is used, and a bag cut off while recording is read
// chunk by chunk up to its last complete chunk, as `rosbag reindex` recovers it.  rosbag_storage
// is still what writes bags (bag_writer.cpp).
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace dvio::sources::bagfile {

/// Leaves the bytes it allocates uninitialized: a chunk buffer is sized from the chunk's header
/// and then filled by the decompressor, so a corrupted size (up to 1 GiB) costs no memory that is
/// not written.
template <class T>
struct UninitializedAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = UninitializedAllocator<U>;
  };
  UninitializedAllocator() = default;
  template <class U>
  UninitializedAllocator(const UninitializedAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
};
using Buffer = std::vector<std::uint8_t, UninitializedAllocator<std::uint8_t>>;

struct Connection {
  std::uint32_t id = 0;
  std::string topic, type, md5, definition;
};

/// One message: its receive time and where it lies (chunk number, offset in the chunk's
/// uncompressed data).
struct Entry {
  std::int64_t ns = 0;
  std::uint32_t chunk = 0;
  std::uint32_t offset = 0;
};

struct Chunk {
  std::uint64_t pos = 0;        ///< byte of the chunk record in the file
  std::uint64_t data_pos = 0;   ///< byte of its (compressed) data
  std::uint32_t data_len = 0;   ///< compressed bytes
  std::uint32_t size = 0;       ///< uncompressed bytes
  std::string compression;      ///< none, bz2, lz4
};

/// How much of the file was read when it had no index (cut off while recording, `.bag.active`).
struct Recovery {
  std::string why;                  ///< why there is no index, for the warning
  std::uint64_t file_bytes = 0;
  std::uint64_t read_bytes = 0;     ///< end of the last complete chunk (with its index records)
  std::size_t chunks = 0;           ///< complete chunks read
};

/// The last few decompressed chunks, shared by the topic readers of one bag: they read the same
/// stretch of time at once (every chunk holds every topic), so each chunk is decompressed about
/// once instead of once per topic.  Bounded: kChunks buffers besides those a reader still holds.
class ChunkCache {
 public:
  static constexpr std::size_t kChunks = 4;
  std::shared_ptr<const Buffer> find(std::uint32_t chunk);
  void put(std::uint32_t chunk, std::shared_ptr<const Buffer> data);

 private:
  std::mutex m_;
  std::deque<std::pair<std::uint32_t, std::shared_ptr<const Buffer>>> recent_;
};

/// The bag's index, built from its index section or, without one, from its chunks; checked.
struct BagIndex {
  std::string path;
  std::uint64_t file_bytes = 0;
  std::vector<Connection> connections;  ///< by the order of their first appearance
  std::vector<Chunk> chunks;
  std::map<std::string, std::vector<Entry>> by_topic;  ///< each sorted by (time, chunk, offset)
  /// Index entries with a receive time of 0, which ROS holds invalid (rosbag_storage drops them
  /// with a console error): left out, counted per topic.
  std::map<std::string, long> invalid_time;
  bool indexed = true;
  Recovery recovery;  ///< when !indexed
  std::shared_ptr<ChunkCache> cache = std::make_shared<ChunkCache>();
};

/// Opens and checks PATH; a bag that fails is an InputError "PATH: not a readable ROS1 bag: at
/// byte N, <what is wrong>."
std::shared_ptr<const BagIndex> readIndex(const std::string& path);

class File;

/// Reads one topic's messages in index order with its own file handle and one chunk in memory.
class TopicCursor {
 public:
  TopicCursor(std::shared_ptr<const BagIndex> index, const std::string& topic);
  ~TopicCursor();
  /// The next message's serialized bytes (valid until the next call) and receive time; false at
  /// the end.  A chunk that does not decompress or a record that does not fit is an InputError.
  bool next(const std::uint8_t*& data, std::size_t& size, std::int64_t& ns);

 private:
  void load(std::uint32_t chunk);
  std::shared_ptr<const BagIndex> index_;
  const std::vector<Entry>* entries_ = nullptr;
  std::size_t i_ = 0;
  std::unique_ptr<File> file_;
  std::int64_t loaded_ = -1;
  std::shared_ptr<const Buffer> buf_;
};

}  // namespace dvio::sources::bagfile
