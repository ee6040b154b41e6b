// Clang's thread-safety annotations, so the compiler checks which mutex guards
// which member (`clang++ -Wthread-safety`; CI builds with it as an error, see
// deploy/thread-safety.sh). Under other compilers they expand to nothing.
//
//   Mutex mu_;
//   int count_ GUARDED_BY(mu_) = 0;
//   void Bump() EXCLUDES(mu_) { MutexLock lock(&mu_); ++count_; }
//   void BumpLocked() REQUIRES(mu_) { ++count_; }
//
// Mutex and MutexLock live in common/mutex.h. Abseil (under gRPC's headers)
// defines some of the same names with the same meaning, so each is defined
// only where it is not already.
#ifndef AIBO_COMMON_THREAD_ANNOTATIONS_H_
#define AIBO_COMMON_THREAD_ANNOTATIONS_H_

#if defined(__clang__)
#define AIBO_THREAD_ANNOTATION_(x) __attribute__((x))
#else
#define AIBO_THREAD_ANNOTATION_(x)
#endif

#ifndef CAPABILITY
#define CAPABILITY(x) AIBO_THREAD_ANNOTATION_(capability(x))
#endif
#ifndef SCOPED_CAPABILITY
#define SCOPED_CAPABILITY AIBO_THREAD_ANNOTATION_(scoped_lockable)
#endif
#ifndef GUARDED_BY
#define GUARDED_BY(x) AIBO_THREAD_ANNOTATION_(guarded_by(x))
#endif
#ifndef PT_GUARDED_BY
#define PT_GUARDED_BY(x) AIBO_THREAD_ANNOTATION_(pt_guarded_by(x))
#endif
#ifndef ACQUIRED_BEFORE
#define ACQUIRED_BEFORE(...) AIBO_THREAD_ANNOTATION_(acquired_before(__VA_ARGS__))
#endif
#ifndef ACQUIRED_AFTER
#define ACQUIRED_AFTER(...) AIBO_THREAD_ANNOTATION_(acquired_after(__VA_ARGS__))
#endif
#ifndef REQUIRES
#define REQUIRES(...) AIBO_THREAD_ANNOTATION_(requires_capability(__VA_ARGS__))
#endif
#ifndef ACQUIRE
#define ACQUIRE(...) AIBO_THREAD_ANNOTATION_(acquire_capability(__VA_ARGS__))
#endif
#ifndef RELEASE
#define RELEASE(...) AIBO_THREAD_ANNOTATION_(release_capability(__VA_ARGS__))
#endif
#ifndef TRY_ACQUIRE
#define TRY_ACQUIRE(...) AIBO_THREAD_ANNOTATION_(try_acquire_capability(__VA_ARGS__))
#endif
#ifndef EXCLUDES
#define EXCLUDES(...) AIBO_THREAD_ANNOTATION_(locks_excluded(__VA_ARGS__))
#endif
#ifndef ASSERT_CAPABILITY
#define ASSERT_CAPABILITY(x) AIBO_THREAD_ANNOTATION_(assert_capability(x))
#endif
#ifndef RETURN_CAPABILITY
#define RETURN_CAPABILITY(x) AIBO_THREAD_ANNOTATION_(lock_returned(x))
#endif
#ifndef NO_THREAD_SAFETY_ANALYSIS
#define NO_THREAD_SAFETY_ANALYSIS AIBO_THREAD_ANNOTATION_(no_thread_safety_analysis)
#endif

#endif  // AIBO_COMMON_THREAD_ANNOTATIONS_H_
