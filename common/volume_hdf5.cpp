#include "volume_hdf5.hpp"

#include "volume_io.hpp"

#include <hdf5.h>

#include <cmath>
#include <limits>
#include <mutex>
#include <utility>
#include <vector>

namespace ertvr {
namespace {

namespace fs = std::filesystem;

// HDF5 prints its error stack to stderr by default; the reader reports errors itself, so that is off
// for the whole process (the serial library keeps one setting for every thread).
void silenceHdf5() {
    static std::once_flag once;
    std::call_once(once, [] { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); });
}

// The most specific message on HDF5's error stack (where the error was detected, for example
// "truncated file: eof = 1400, ..." or "filter returned failure during read"), then the stack is cleared.
std::string hdf5Reason() {
    std::string reason;
    H5Ewalk2(
        H5E_DEFAULT, H5E_WALK_UPWARD,
        [](unsigned n, const H5E_error2_t* e, void* out) -> herr_t {
            if (n == 0 && e->desc) *static_cast<std::string*>(out) = e->desc;
            return 0;
        },
        &reason);
    H5Eclear2(H5E_DEFAULT);
    return reason.empty() ? "HDF5 gave no reason" : reason;
}

// Owns one HDF5 identifier (file, dataset, dataspace, type or attribute) and closes it with `close`.
class Id {
public:
    Id() = default;
    Id(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
    Id(Id&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), close_(o.close_) {}
    Id& operator=(Id&& o) noexcept {
        std::swap(id_, o.id_);
        std::swap(close_, o.close_);
        return *this;
    }
    ~Id() {
        if (id_ >= 0) close_(id_);
    }
    Id(const Id&) = delete;
    Id& operator=(const Id&) = delete;
    hid_t get() const { return id_; }
    bool valid() const { return id_ >= 0; }

private:
    hid_t id_ = H5I_INVALID_HID;
    herr_t (*close_)(hid_t) = nullptr;
};

// The dataset paths of the file, for the message when the one asked for is missing.
std::string listDatasets(hid_t file) {
    std::string names;
    H5Ovisit(
        file, H5_INDEX_NAME, H5_ITER_NATIVE,
        [](hid_t, const char* name, const H5O_info_t* info, void* out) -> herr_t {
            auto& list = *static_cast<std::string*>(out);
            if (info->type != H5O_TYPE_DATASET) return 0;
            if (list.size() > 200) return 1;  // enough to recognise the file
            list += (list.empty() ? "/" : ", /") + std::string(name);
            return 0;
        },
        &names);
    H5Eclear2(H5E_DEFAULT);
    return names.empty() ? "none" : names;
}

hid_t memoryType(VoxelType type) {
    switch (type) {
        case VoxelType::UInt8: return H5T_NATIVE_UINT8;
        case VoxelType::Int16: return H5T_NATIVE_INT16;
        case VoxelType::UInt16: return H5T_NATIVE_UINT16;
        case VoxelType::Float32: break;
    }
    return H5T_NATIVE_FLOAT;
}

}  // namespace

struct Hdf5Dataset::Impl {
    fs::path file;
    std::string name;
    Id fileId, dataset;
    VolumeHeader header;

    // "<file>: dataset /name: <what>", the form of every volume error.
    [[noreturn]] void fail(const std::string& what) const {
        throw VolumeError(file.string() + ": dataset " + name + ": " + what);
    }

    VoxelType voxelType() const {
        const Id type(H5Dget_type(dataset.get()), H5Tclose);
        if (!type.valid()) fail("cannot read its type (" + hdf5Reason() + ")");
        const H5T_class_t kind = H5Tget_class(type.get());
        const std::size_t size = H5Tget_size(type.get());
        if (kind == H5T_INTEGER) {
            const bool isSigned = H5Tget_sign(type.get()) == H5T_SGN_2;
            if (size == 1 && !isSigned) return VoxelType::UInt8;
            if (size == 2) return isSigned ? VoxelType::Int16 : VoxelType::UInt16;
            fail("unsupported type: " + std::string(isSigned ? "int" : "uint") + std::to_string(8 * size) +
                 " (supported: uint8, int16, uint16, float32, float64)");
        }
        if (kind == H5T_FLOAT && (size == 4 || size == 8)) return VoxelType::Float32;
        const char* what = kind == H5T_FLOAT     ? "a float type other than float32 and float64"
                           : kind == H5T_STRING   ? "strings"
                           : kind == H5T_COMPOUND ? "a compound type"
                                                  : "a type that is not a number";
        fail(std::string("unsupported type: ") + what + " (supported: uint8, int16, uint16, float32, float64)");
    }

    // The spacing attribute in x y z order, when the dataset has one: "spacing" (x y z) first, then
    // "element_size_um" (z y x).
    std::array<double, 3> spacing() const {
        for (const char* attribute : {"spacing", "element_size_um"}) {
            const htri_t exists = H5Aexists(dataset.get(), attribute);
            if (exists < 0) fail(std::string("attribute ") + attribute + ": " + hdf5Reason());
            if (exists == 0) continue;
            const Id attr(H5Aopen(dataset.get(), attribute, H5P_DEFAULT), H5Aclose);
            const Id space(attr.valid() ? H5Aget_space(attr.get()) : H5I_INVALID_HID, H5Sclose);
            const Id type(attr.valid() ? H5Aget_type(attr.get()) : H5I_INVALID_HID, H5Tclose);
            const std::string where = std::string("attribute ") + attribute + ": ";
            if (!space.valid() || !type.valid()) fail(where + hdf5Reason());
            const H5T_class_t kind = H5Tget_class(type.get());
            if ((kind != H5T_INTEGER && kind != H5T_FLOAT) || H5Sget_simple_extent_npoints(space.get()) != 3)
                fail(where + "expected 3 numbers");
            std::array<double, 3> values{};
            if (H5Aread(attr.get(), H5T_NATIVE_DOUBLE, values.data()) < 0) fail(where + hdf5Reason());
            for (const double v : values)
                if (!std::isfinite(v) || v == 0) fail(where + "every spacing must be finite and non-zero");
            if (std::string(attribute) == "element_size_um") std::swap(values[0], values[2]);
            return {std::abs(values[0]), std::abs(values[1]), std::abs(values[2])};
        }
        return {1.0, 1.0, 1.0};
    }
};

Hdf5Dataset::Hdf5Dataset(const fs::path& file, const std::string& dataset) : impl_(std::make_unique<Impl>()) {
    silenceHdf5();
    Impl& d = *impl_;
    d.file = file;
    d.name = dataset;
    const auto failFile = [&](const std::string& field, const std::string& what) {
        throw VolumeError(file.string() + ": " + field + ": " + what);
    };
    if (dataset.empty())
        failFile("dataset", "an HDF5 volume needs the path of its dataset (\"dataset\": \"/group/name\", --dataset)");
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) failFile("cannot open", fs::exists(file, ec) ? "not a regular file" : "No such file or directory");
    if (!isHdf5File(file)) failFile("format", "not an HDF5 file (no HDF5 signature)");

    d.fileId = Id(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (!d.fileId.valid()) failFile("open", "HDF5 cannot open it: " + hdf5Reason());
    // A missing link, a missing group on the way and a group in the dataset's place all fail here.
    d.dataset = Id(H5Dopen2(d.fileId.get(), dataset.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d.dataset.valid()) {
        H5Eclear2(H5E_DEFAULT);
        d.fail("no such dataset in the file (datasets: " + listDatasets(d.fileId.get()) + ")");
    }

    const Id space(H5Dget_space(d.dataset.get()), H5Sclose);
    if (!space.valid()) d.fail("cannot read its shape (" + hdf5Reason() + ")");
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank != 3) d.fail("rank " + std::to_string(rank) + "; expected a 3-D dataset (z, y, x)");
    hsize_t shape[3] = {};
    H5Sget_simple_extent_dims(space.get(), shape, nullptr);
    for (int a = 0; a < 3; ++a)
        if (shape[a] < 1 || shape[a] > static_cast<hsize_t>(std::numeric_limits<int>::max()))
            d.fail("shape " + std::to_string(shape[0]) + " x " + std::to_string(shape[1]) + " x " +
                   std::to_string(shape[2]) + ": every dimension must be in [1, 2^31)");
    d.header.dims = {static_cast<int>(shape[2]), static_cast<int>(shape[1]), static_cast<int>(shape[0])};
    d.header.type = d.voxelType();
    d.header.spacing = d.spacing();
}

Hdf5Dataset::~Hdf5Dataset() = default;
Hdf5Dataset::Hdf5Dataset(Hdf5Dataset&&) noexcept = default;
Hdf5Dataset& Hdf5Dataset::operator=(Hdf5Dataset&&) noexcept = default;

const VolumeHeader& Hdf5Dataset::header() const { return impl_->header; }

void Hdf5Dataset::read(const VoxelBox& box, VoxelType type, void* out) const {
    const Impl& d = *impl_;
    const hsize_t start[3] = {static_cast<hsize_t>(box.lo[2]), static_cast<hsize_t>(box.lo[1]),
                              static_cast<hsize_t>(box.lo[0])};
    const auto dims = box.dims();
    const hsize_t count[3] = {static_cast<hsize_t>(dims[2]), static_cast<hsize_t>(dims[1]),
                              static_cast<hsize_t>(dims[0])};
    const Id fileSpace(H5Dget_space(d.dataset.get()), H5Sclose);
    const Id memorySpace(H5Screate_simple(3, count, nullptr), H5Sclose);
    if (!fileSpace.valid() || !memorySpace.valid() ||
        H5Sselect_hyperslab(fileSpace.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) < 0)
        d.fail("cannot select " + toString(box) + " (" + hdf5Reason() + ")");
    if (H5Dread(d.dataset.get(), memoryType(type), memorySpace.get(), fileSpace.get(), H5P_DEFAULT, out) < 0)
        d.fail("reading " + toString(box) + " failed (" + hdf5Reason() + "); the file is truncated or damaged");
}

bool isHdf5File(const fs::path& file) {
    silenceHdf5();
    const htri_t is = H5Fis_hdf5(file.c_str());
    H5Eclear2(H5E_DEFAULT);
    return is > 0;
}

}  // namespace ertvr
