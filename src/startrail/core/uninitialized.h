#pragma once
// Buffers that a writer fills completely, allocated without being zeroed first.
//
// std::vector<T>(n) and resize(n) value-initialise, i.e. zero, every element: for a
// frame-sized buffer that a decoder or renderer overwrites at once, that is a wasted pass
// over memory (4 MB for a 1024² float frame). DefaultInitAllocator default-initialises
// instead: for arithmetic types resize(n) and vector(n) leave the new elements
// indeterminate, to be written before they are read. Everything else (vector(n, value),
// assign, insert, push_back, copies) is unchanged.
//   std::vector<float, DefaultInitAllocator<float>> buf;
//   buf.resize(n);  // no memset: every element must be written before it is read
#include <memory>
#include <new>
#include <type_traits>
#include <utility>

namespace startrail {

// Tag: "construct without initialising the contents; the caller writes every element".
struct Uninitialized {
  explicit Uninitialized() = default;
};
inline constexpr Uninitialized kUninitialized{};

template <class T, class Base = std::allocator<T>>
class DefaultInitAllocator : public Base {
  using Traits = std::allocator_traits<Base>;

 public:
  template <class U>
  struct rebind {
    using other = DefaultInitAllocator<U, typename Traits::template rebind_alloc<U>>;
  };
  using Base::Base;
  DefaultInitAllocator() = default;
  template <class U, class B>
  DefaultInitAllocator(const DefaultInitAllocator<U, B>& other) noexcept : Base(other) {}

  // value-initialisation (no arguments) becomes default-initialisation
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    Traits::construct(static_cast<Base&>(*this), p, std::forward<Args>(args)...);
  }
};

template <class T, class A, class U, class B>
bool operator==(const DefaultInitAllocator<T, A>&, const DefaultInitAllocator<U, B>&) noexcept {
  return true;
}

}  // namespace startrail
