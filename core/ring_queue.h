#pragma once

#include <cstddef>
#include <vector>

namespace pedonav::core {

// FIFO on a power-of-two ring that grows by doubling and never shrinks, so a stage that keeps a
// bounded window allocates only while it warms up, not per sample. Copying copies the contents.
template <typename T>
class RingQueue {
 public:
  bool empty() const { return size_ == 0; }
  std::size_t size() const { return size_; }

  const T& front() const { return storage_[head_]; }
  const T& back() const { return storage_[(head_ + size_ - 1) & mask()]; }
  const T& operator[](std::size_t i) const { return storage_[(head_ + i) & mask()]; }

  void push_back(const T& value) {
    if (size_ == storage_.size()) grow();
    storage_[(head_ + size_) & mask()] = value;
    ++size_;
  }

  void pop_front() {
    head_ = (head_ + 1) & mask();
    --size_;
  }

  void clear() {
    head_ = 0;
    size_ = 0;
  }

 private:
  std::size_t mask() const { return storage_.size() - 1; }

  void grow() {
    std::vector<T> bigger(storage_.empty() ? 16 : storage_.size() * 2);
    for (std::size_t i = 0; i < size_; ++i) bigger[i] = (*this)[i];
    storage_ = std::move(bigger);
    head_ = 0;
  }

  std::vector<T> storage_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace pedonav::core
