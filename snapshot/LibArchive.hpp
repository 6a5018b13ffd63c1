// libarchive, loaded when an archive is first touched (dlopen) instead of at every process start:
// with its chain of shared libraries (libxml2, ICU, nettle, acl, lzma, lz4, bz2) it cost about
// 2-3 ms of each branch process's start, and only the archive commands use it.
//
// Private to snapshot/Archive.cpp, included after <archive.h> inside namespace grainfork's
// unnamed namespace: every libarchive function Archive.cpp calls is listed here once, and the
// name then denotes a function object that calls the loaded library. Unqualified calls find the
// object first, and since it is not a function, argument-dependent lookup does not add the
// global declaration: the executable has no reference to libarchive at all.

// Needs <archive.h>, <dlfcn.h>, <string> and engine/Error.hpp included before.

#define GRAINFORK_LIBARCHIVE_FUNCTIONS(X)      \
    X(archive_read_new)                        \
    X(archive_read_free)                       \
    X(archive_read_support_filter_all)         \
    X(archive_read_support_format_tar)         \
    X(archive_read_open_filename)              \
    X(archive_read_next_header)                \
    X(archive_read_data_block)                 \
    X(archive_write_new)                       \
    X(archive_write_free)                      \
    X(archive_write_set_format_pax_restricted) \
    X(archive_write_set_bytes_in_last_block)   \
    X(archive_write_add_filter_zstd)           \
    X(archive_write_open)                      \
    X(archive_write_header)                    \
    X(archive_write_data)                      \
    X(archive_write_close)                     \
    X(archive_error_string)                    \
    X(archive_set_error)                       \
    X(archive_entry_new)                       \
    X(archive_entry_free)                      \
    X(archive_entry_pathname)                  \
    X(archive_entry_filetype)                  \
    X(archive_entry_perm)                      \
    X(archive_entry_mtime)                     \
    X(archive_entry_mtime_nsec)                \
    X(archive_entry_set_pathname)              \
    X(archive_entry_set_size)                  \
    X(archive_entry_set_filetype)              \
    X(archive_entry_set_perm)                  \
    X(archive_entry_set_mtime)

/// The library's functions, resolved once (thread-safe static initialisation); a missing
/// library or symbol is a grainfork::Error naming it.
struct LibArchive {
#define GRAINFORK_LA_POINTER(f) decltype(&::f) f = nullptr;
    GRAINFORK_LIBARCHIVE_FUNCTIONS(GRAINFORK_LA_POINTER)
#undef GRAINFORK_LA_POINTER

    static const LibArchive& get() {
        static const LibArchive lib = load();
        return lib;
    }

  private:
    static LibArchive load() {
        // GRAINFORK_LIBARCHIVE_SONAME: the library CMake found, by its soname
        void* h = ::dlopen(GRAINFORK_LIBARCHIVE_SONAME, RTLD_NOW | RTLD_LOCAL);
        if (!h)
            throw Error(std::string("archives need libarchive (") + GRAINFORK_LIBARCHIVE_SONAME +
                        "), which could not be loaded: " + ::dlerror() +
                        " (Debian: apt-get install libarchive13)");
        LibArchive lib;
#define GRAINFORK_LA_RESOLVE(f)                                \
    lib.f = reinterpret_cast<decltype(&::f)>(::dlsym(h, #f));  \
    if (!lib.f)                                                \
        throw Error(std::string(GRAINFORK_LIBARCHIVE_SONAME) + \
                    " has no " #f " (libarchive too old for grainfork's archives)");
        GRAINFORK_LIBARCHIVE_FUNCTIONS(GRAINFORK_LA_RESOLVE)
#undef GRAINFORK_LA_RESOLVE
        return lib;  // the handle stays open for the process
    }
};

#define GRAINFORK_LA_CALL(f)                  \
    constexpr struct {                        \
        template <class... A>                 \
        auto operator()(A... a) const {       \
            return LibArchive::get().f(a...); \
        }                                     \
    } f{};
GRAINFORK_LIBARCHIVE_FUNCTIONS(GRAINFORK_LA_CALL)
#undef GRAINFORK_LA_CALL
