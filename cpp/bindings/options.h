// BindOptions<T>: the one binding of an options struct, modelled on pycolmap's MakeDataclass.
//
//   BindOptions<ExtractOptions>(m, "ExtractOptions", "doc", CheckWhy<ExtractOptions>)
//       .field("threshold_dn", &ExtractOptions::threshold_dn, "fixed mode: bright pixels >= this, DN")
//       ...;
//
// gives the Python class, for every struct alike:
//   T(**fields), T(dict)        construction (keys as in files: a .scaled() field by its file name) (unknown key, wrong type or failed check: ValueError)
//   T.from_dict(d, section, base)  the same over base's values, errors naming the key path: "extract.threshold_dn:
//                               expected an integer, got 'abc'" (a YAML section maps onto T)
//   t.todict()                  every field, nested options as dicts, enums by name: loadable back
//   T.fields()                  {name: docstring}, in declaration order
//   t.check()                   None, or ValueError naming the field (the struct's own Check)
//   ==, repr, copy, pickle      by value (through todict)
// A field is declared once here, with its docstring; Python derives defaults and docs from it.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>

#include <cctype>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace ptm::bindings {

namespace options_detail {

namespace py = pybind11;

inline std::string KeyPath(const std::string& section, const std::string& key) {
  return section.empty() ? key : section + "." + key;
}

inline std::string Repr(py::handle v) { return py::repr(v).cast<std::string>(); }

[[noreturn]] inline void Fail(const std::string& path, const std::string& why) {
  throw py::value_error(path + ": " + why);
}

// What each options type registered: its fields (name, docstring, conversions) and its check.
template <typename T>
struct Registry {
  struct Field {
    std::string name, doc;
    std::function<void(T&, py::handle, const std::string&)> set;  // value, key path
    std::function<py::object(const T&)> get;
  };
  std::string name;
  std::vector<Field> fields;
  std::function<std::string(const T&)> check;  // "" = valid, else why

  static Registry& Get() {
    static Registry r;
    return r;
  }
  const Field* Find(const std::string& key) const {
    for (const auto& f : fields)
      if (f.name == key) return &f;
    return nullptr;
  }
  std::string Known() const {
    std::string s;
    for (const auto& f : fields) s += (s.empty() ? "" : ", ") + f.name;
    return s;
  }
};

// Strict scalar conversions: YAML true is no number, 1.5 no integer, "3" nothing but a string.
template <typename V, typename = void>
struct Scalar;

template <>
struct Scalar<bool> {
  static bool From(py::handle v, const std::string& path) {
    if (!PyBool_Check(v.ptr())) Fail(path, "expected true or false, got " + Repr(v));
    return v.ptr() == Py_True;
  }
  static py::object To(bool b) { return py::bool_(b); }
};

template <typename V>
struct Scalar<V, std::enable_if_t<std::is_integral_v<V> && !std::is_same_v<V, bool>>> {
  static V From(py::handle v, const std::string& path) {
    if (PyBool_Check(v.ptr()) || !PyIndex_Check(v.ptr()))
      Fail(path, "expected an integer, got " + Repr(v));
    const py::int_ i = py::reinterpret_steal<py::int_>(PyNumber_Index(v.ptr()));
    const py::int_ lo(std::numeric_limits<V>::min()), hi(std::numeric_limits<V>::max());
    if (i < lo || i > hi)
      Fail(path, Repr(v) + " is out of range (an integer in " + std::to_string(std::numeric_limits<V>::min()) +
                     ".." + std::to_string(std::numeric_limits<V>::max()) + ")");
    return i.cast<V>();
  }
  static py::object To(V x) { return py::int_(x); }
};

template <>
struct Scalar<double> {
  static double From(py::handle v, const std::string& path) {
    if (PyBool_Check(v.ptr()) || !(PyFloat_Check(v.ptr()) || PyIndex_Check(v.ptr())))
      Fail(path, "expected a number, got " + Repr(v));
    const double d = PyFloat_Check(v.ptr()) ? PyFloat_AsDouble(v.ptr()) : v.cast<py::int_>().cast<double>();
    if (!std::isfinite(d)) Fail(path, "expected a finite number, got " + Repr(v));
    return d;
  }
  static py::object To(double x) { return py::float_(x); }
};

template <>
struct Scalar<std::string> {
  static std::string From(py::handle v, const std::string& path) {
    if (!PyUnicode_Check(v.ptr())) Fail(path, "expected a string, got " + Repr(v));
    return v.cast<std::string>();
  }
  static py::object To(const std::string& s) { return py::str(s); }
};

template <typename T>
T FromDict(py::handle data, const std::string& section, bool check, const T* base = nullptr);
template <typename T>
py::dict ToDict(const T& o);

// A nested options struct: a mapping (its own section) or an instance.
template <typename F>
F NestedFrom(py::handle v, const std::string& path) {
  if (py::isinstance<F>(v)) return v.cast<F>();
  if (!PyDict_Check(v.ptr())) Fail(path, "expected a mapping, got " + Repr(v));
  return FromDict<F>(v, path, false);  // the enclosing struct's check covers it
}

// "ExtractOptions: threshold_dn must be ..." -> ("section.threshold_dn", "must be ...") when the
// message names a field; otherwise (section, the message).
template <typename T>
std::pair<std::string, std::string> WhereAndWhy(const std::string& msg, const std::string& section) {
  const auto& r = Registry<T>::Get();
  std::string m = msg;
  // Drop the struct's own prefix ("ExtractOptions: ", "invalid labeler options: ").
  const size_t colon = m.find(": ");
  if (colon != std::string::npos && colon > 7 &&
      (m.compare(colon - 7, 7, "Options") == 0 || m.compare(colon - 7, 7, "options") == 0))
    m = m.substr(colon + 2);
  size_t n = 0;
  while (n < m.size() && (std::isalnum(static_cast<unsigned char>(m[n])) || m[n] == '_')) ++n;
  const std::string word = m.substr(0, n);
  if (r.Find(word) && n < m.size() && (m[n] == ' ' || m[n] == ':')) {
    std::string rest = m.substr(n);
    while (!rest.empty() && (rest[0] == ' ' || rest[0] == ':' || rest[0] == '=')) rest.erase(0, 1);
    return {KeyPath(section, word), rest};
  }
  return {section.empty() ? r.name : section, m};
}

template <typename T>
T FromDict(py::handle data, const std::string& section, bool check, const T* base) {
  const auto& r = Registry<T>::Get();
  T out = base ? *base : T{};
  if (!data.is_none()) {
    if (!PyDict_Check(data.ptr()))
      Fail(section.empty() ? r.name : section, "expected a mapping, got " + Repr(data));
    for (const auto& kv : py::reinterpret_borrow<py::dict>(data)) {
      const std::string key = py::str(kv.first).cast<std::string>();
      const auto* f = r.Find(key);
      if (!f) Fail(KeyPath(section, key), "unknown key of " + r.name + " (known keys: " + r.Known() + ")");
      f->set(out, kv.second, KeyPath(section, key));
    }
  }
  if (check && r.check) {
    const std::string why = r.check(out);
    if (!why.empty()) {
      const auto [where, what] = WhereAndWhy<T>(why, section);
      Fail(where, what);
    }
  }
  return out;
}

template <typename T>
py::dict ToDict(const T& o) {
  py::dict d;
  for (const auto& f : Registry<T>::Get().fields) d[py::str(f.name)] = f.get(o);
  return d;
}

}  // namespace options_detail

// The struct's own validation as one "" / why function, whichever form it has.
template <typename T, typename = void>
struct HasCheckWhy : std::false_type {};
template <typename T>
struct HasCheckWhy<T, std::void_t<decltype(std::declval<const T&>().Check(static_cast<std::string*>(nullptr)))>>
    : std::true_type {};

template <typename T>
std::string CheckWhy(const T& o) {  // bool Check(std::string* why), else bool IsValid(std::string* why)
  std::string why;
  if constexpr (HasCheckWhy<T>::value) {
    return o.Check(&why) ? "" : why;
  } else {
    return o.IsValid(&why) ? "" : why;
  }
}
template <typename T>
std::string CheckThrows(const T& o) {  // void Check() throwing std::invalid_argument
  try {
    o.Check();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}
template <typename T>
std::string NoCheck(const T&) {
  return "";
}

template <typename T>
class BindOptions {
 public:
  using Class = pybind11::class_<T>;

  BindOptions(pybind11::module_& m, const char* name, const char* doc, std::string (*check)(const T&))
      : cls_(m, name, doc) {
    namespace py = pybind11;
    namespace d = options_detail;
    auto& r = d::Registry<T>::Get();
    r.name = name;
    r.check = check;
    cls_.def(py::init([](py::dict data) { return d::FromDict<T>(data, "", true); }), py::arg("data"),
             "From a mapping of field names (unknown key, wrong type or failed check: ValueError)")
        .def(py::init([](py::kwargs kw) { return d::FromDict<T>(kw, "", true); }),
             "From keyword fields; none given: the defaults")
        .def_static(
            "from_dict",
            [](py::object data, const std::string& section, const T* base) {
              return d::FromDict<T>(data, section, true, base);
            },
            py::arg("data"), py::arg("section") = "", py::arg("base") = py::none(),
            "From a mapping (a YAML section) over `base` (default: the struct's defaults); errors "
            "name the key path under `section`")
        .def("todict", [](const T& o) { return d::ToDict(o); }, "Every field as plain data (loadable back)")
        .def_static(
            "fields",
            []() {
              py::dict out;
              for (const auto& f : d::Registry<T>::Get().fields) out[py::str(f.name)] = f.doc;
              return out;
            },
            "{field name: docstring}, in declaration order")
        .def(
            "check",
            [](const T& o) {
              const std::string why = d::Registry<T>::Get().check(o);
              if (!why.empty()) throw py::value_error(why);
            },
            "None if valid, else ValueError naming the field and its value")
        .def("__eq__",
             [](const T& a, py::object b) {
               return py::isinstance<T>(b) && d::ToDict(a).equal(d::ToDict(b.cast<const T&>()));
             })
        .def("__repr__",
             [](const T& o) {
               std::string s = d::Registry<T>::Get().name + "(";
               bool first = true;
               for (const auto& kv : d::ToDict(o)) {
                 s += (first ? "" : ", ") + py::str(kv.first).cast<std::string>() + "=" + d::Repr(kv.second);
                 first = false;
               }
               return s + ")";
             })
        .def("__copy__", [](const T& o) { return T(o); })
        .def("__deepcopy__", [](const T& o, py::dict) { return T(o); }, py::arg("memo"))
        .def(py::pickle([](const T& o) { return d::ToDict(o); },
                        [](py::dict s) { return d::FromDict<T>(s, "", false); }));
  }

  // A scalar field (bool, integer, double, std::string).
  template <typename V>
  BindOptions& field(const char* name, V T::*member, const char* doc) {
    namespace d = options_detail;
    Add(name, doc, [member](T& o, pybind11::handle v, const std::string& p) { o.*member = d::Scalar<V>::From(v, p); },
        [member](const T& o) { return d::Scalar<V>::To(o.*member); });
    cls_.def_readwrite(name, member, doc);
    return *this;
  }

  // A double the files give in another unit: file value = struct value * per_unit (e.g. the
  // struct's seconds as milliseconds: "rise_time_ms", per_unit 1e3). The attribute keeps the
  // struct's name and unit.
  BindOptions& scaled(const char* file_name, const char* attr_name, double T::*member, double per_unit,
                      const char* doc) {
    namespace d = options_detail;
    Add(file_name, doc,
        [member, per_unit](T& o, pybind11::handle v, const std::string& p) {
          o.*member = d::Scalar<double>::From(v, p) / per_unit;
        },
        [member, per_unit](const T& o) { return d::Scalar<double>::To(o.*member * per_unit); });
    cls_.def_readwrite(attr_name, member, (std::string(doc) + " (attribute in struct units; files: " +
                                           file_name + ")").c_str());
    return *this;
  }

  // A fixed-size vector of doubles: a list of N numbers in files.
  template <int N>
  BindOptions& field(const char* name, Eigen::Matrix<double, N, 1> T::*member, const char* doc) {
    namespace py = pybind11;
    namespace d = options_detail;
    Add(name, doc,
        [member](T& o, py::handle v, const std::string& p) {
          if (!PyList_Check(v.ptr()) && !PyTuple_Check(v.ptr()))
            d::Fail(p, "expected a list of " + std::to_string(N) + " numbers, got " + d::Repr(v));
          const py::sequence seq = py::reinterpret_borrow<py::sequence>(v);
          if (static_cast<int>(seq.size()) != N)
            d::Fail(p, "expected a list of " + std::to_string(N) + " numbers, got " + std::to_string(seq.size()));
          for (int i = 0; i < N; ++i)
            (o.*member)[i] = d::Scalar<double>::From(seq[i], p + "[" + std::to_string(i) + "]");
        },
        [member](const T& o) -> py::object {
          py::list l;
          for (int i = 0; i < N; ++i) l.append(py::float_((o.*member)[i]));
          return std::move(l);
        });
    cls_.def_readwrite(name, member, doc);
    return *this;
  }

  // An enum field, named in files by the given words (also accepts the bound enum value).
  template <typename E>
  BindOptions& field(const char* name, E T::*member, const char* doc, std::vector<std::pair<std::string, E>> names) {
    namespace py = pybind11;
    namespace d = options_detail;
    std::string allowed;
    for (const auto& n : names) allowed += (allowed.empty() ? "" : ", ") + n.first;
    const std::string doc_allowed = std::string(doc) + " (" + allowed + ")";
    Add(name, doc_allowed.c_str(),
        [member, names, allowed](T& o, py::handle v, const std::string& p) {
          if (PyUnicode_Check(v.ptr())) {
            std::string s = v.cast<std::string>();
            for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
            for (const auto& n : names)
              if (n.first == s) {
                o.*member = n.second;
                return;
              }
          } else if (py::isinstance<E>(v)) {
            o.*member = v.cast<E>();
            return;
          }
          d::Fail(p, "expected one of " + allowed + ", got " + d::Repr(v));
        },
        [member, names](const T& o) -> py::object {
          for (const auto& n : names)
            if (n.second == o.*member) return py::str(n.first);
          return py::none();
        });
    cls_.def_readwrite(name, member, doc_allowed.c_str());
    return *this;
  }

  // A nested options struct (itself bound with BindOptions): a sub-mapping in files.
  template <typename F>
  BindOptions& nested(const char* name, F T::*member, const char* doc) {
    namespace d = options_detail;
    Add(name, doc, [member](T& o, pybind11::handle v, const std::string& p) { o.*member = d::NestedFrom<F>(v, p); },
        [member](const T& o) -> pybind11::object { return d::ToDict(o.*member); });
    cls_.def_readwrite(name, member, doc);
    return *this;
  }

  // A list of nested options structs.
  template <typename F>
  BindOptions& list(const char* name, std::vector<F> T::*member, const char* doc) {
    namespace py = pybind11;
    namespace d = options_detail;
    Add(name, doc,
        [member](T& o, py::handle v, const std::string& p) {
          if (!PyList_Check(v.ptr()) && !PyTuple_Check(v.ptr())) d::Fail(p, "expected a list, got " + d::Repr(v));
          std::vector<F> out;
          size_t i = 0;
          for (const auto& item : v) out.push_back(d::NestedFrom<F>(item, p + "[" + std::to_string(i++) + "]"));
          o.*member = std::move(out);
        },
        [member](const T& o) -> py::object {
          py::list l;
          for (const auto& x : o.*member) l.append(d::ToDict(x));
          return std::move(l);
        });
    cls_.def_readwrite(name, member, doc);
    return *this;
  }

  Class& cls() { return cls_; }

 private:
  void Add(const char* name, const char* doc,
           std::function<void(T&, pybind11::handle, const std::string&)> set,
           std::function<pybind11::object(const T&)> get) {
    options_detail::Registry<T>::Get().fields.push_back({name, doc, std::move(set), std::move(get)});
  }
  Class cls_;
};

}  // namespace ptm::bindings
