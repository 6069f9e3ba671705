// The MANO model: synthetic model properties, validation messages, millimetre detection,
// the left shapedirs defect, and the HDF5 model file (round trip and bad files).
#include "temp_dir.h"
#include "human/mano_model.h"

#include <gtest/gtest.h>

#include <H5Cpp.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "human/mano_io.h"
#include "human/mano_lbs.h"
#include "test_util.h"

namespace gala::human {
namespace {

std::string temp_path(const std::string& name) {
  static const auto dir = gala::test_support::scratch_dir("human_test");
  return (dir / name).string();
}

TEST(SyntheticMano, HasManoShapesAndSemantics) {
  const ManoArrays a = make_synthetic_mano_arrays(Side::kRight);
  EXPECT_EQ(a.v_template.rows(), 778);
  EXPECT_EQ(a.faces.rows(), 1532);
  EXPECT_EQ(a.weights.cols(), 16);
  EXPECT_EQ(a.posedirs.rows(), 3 * 778);
  EXPECT_EQ(a.posedirs.cols(), 135);
  EXPECT_EQ(a.shapedirs.cols(), 10);
  EXPECT_EQ(a.j_regressor.rows(), 16);
  EXPECT_EQ(a.parents, kManoParents);
  // the J_regressor reproduces the joints of the design: wrist at the origin, middle MCP
  const Joints16 J = a.j_regressor * a.v_template;
  EXPECT_LT(J.row(0).norm(), 1e-12);
  EXPECT_LT((J.row(4) - Eigen::RowVector3d(0.095, 0, -0.005)).norm(), 1e-12);
  // fingertip apexes at the smplx tip ids: the farthest vertices along each finger
  const Eigen::RowVector3d tip_index = a.v_template.row(kSmplxTipVertices[1]);
  EXPECT_NEAR((tip_index - J.row(3)).norm(), 0.020, 1e-9);  // DIP → tip = distal length
  // tips are skinned by the distal joints only
  EXPECT_DOUBLE_EQ(a.weights(kSmplxTipVertices[0], 15), 1.0);
  EXPECT_DOUBLE_EQ(a.weights(kSmplxTipVertices[4], 9), 1.0);
  // PCA basis orthonormal
  EXPECT_LT((a.hands_components * a.hands_components.transpose() - Eigen::MatrixXd::Identity(45, 45)).norm(), 1e-9);
  // mesh closed and outward: positive volume
  geometry::TriangleMesh mesh{a.v_template, a.faces};
  EXPECT_TRUE(mesh.validate().is_ok());
  double vol = 0;
  for (int f = 0; f < mesh.num_faces(); ++f)
    vol +=
        mesh.vertices.row(a.faces(f, 0)).dot(mesh.vertices.row(a.faces(f, 1)).cross(mesh.vertices.row(a.faces(f, 2))));
  EXPECT_GT(vol / 6, 5e-5);  // m³, a hand is ~4e-4
}

TEST(ManoModelCreate, WrongShapesAndNaNHaveSpecificMessages) {
  ManoArrays a = make_synthetic_mano_arrays(Side::kRight);
  {
    ManoArrays b = a;
    b.posedirs.conservativeResize(Eigen::NoChange, 100);
    auto r = ManoModel::create(b, Side::kRight);
    ASSERT_FALSE(r.is_ok());
    EXPECT_EQ(r.status().message(), "posedirs has shape 778×3×100, expected 778×3×135");
    EXPECT_EQ(r.status().where().field, "posedirs");
  }
  {
    ManoArrays b = a;
    b.j_regressor.resize(21, 778);
    b.j_regressor.setConstant(1.0 / 778);
    EXPECT_EQ(ManoModel::create(b, Side::kRight).status().message(), "J_regressor has shape 21×778, expected 16×778");
  }
  {
    ManoArrays b = a;
    b.shapedirs(30, 2) = std::nan("");
    EXPECT_EQ(ManoModel::create(b, Side::kRight).status().message(),
              "shapedirs has a non-finite value at row 30, column 2");
  }
  {
    ManoArrays b = a;
    b.parents[5] = 0;
    EXPECT_EQ(ManoModel::create(b, Side::kRight).status().where().field, "kintree_parents");
  }
  {
    ManoArrays b = a;
    b.weights(7, 0) += 0.5;
    EXPECT_EQ(ManoModel::create(b, Side::kRight).status().message(), "weights row 7 sums to 1.5 (expected 1, all ≥ 0)");
  }
  {
    ManoArrays b = a;
    b.faces(3, 1) = 9999;
    EXPECT_EQ(ManoModel::create(b, Side::kRight).status().message(), "f row 3 has vertex index 9999 outside [0, 778)");
  }
}

TEST(ManoModelCreate, MillimetreModelIsDetectedAndConverted) {
  ManoArrays a = make_synthetic_mano_arrays(Side::kRight);
  const ManoArrays metres = a;
  a.v_template *= 1000;
  a.posedirs *= 1000;
  a.shapedirs *= 1000;
  ManoModelReport rep;
  const ManoModel m = value_or_throw(ManoModel::create(a, Side::kRight, {}, &rep));
  EXPECT_TRUE(rep.converted_from_millimetres);
  ASSERT_EQ(rep.notes.size(), 1u);
  EXPECT_LT((m.arrays().v_template - metres.v_template).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((m.arrays().shapedirs - metres.shapedirs).cwiseAbs().maxCoeff(), 1e-12);
  ManoModelReport rep2;
  (void)value_or_throw(ManoModel::create(metres, Side::kRight, {}, &rep2));
  EXPECT_FALSE(rep2.converted_from_millimetres);
}

TEST(ManoModelCreate, LeftShapedirsDefectIsDetectedAndFixed) {
  const ManoArrays right = make_synthetic_mano_arrays(Side::kRight);
  const ManoArrays good = make_synthetic_mano_arrays(Side::kLeft);
  ManoArrays bad = make_synthetic_mano_arrays(Side::kLeft, {.left_shapedirs_defect = true});
  ManoArrays good_copy = good;
  EXPECT_FALSE(value_or_throw(fix_left_shapedirs(&good_copy, right)));
  EXPECT_EQ(good_copy.shapedirs, good.shapedirs);
  EXPECT_TRUE(value_or_throw(fix_left_shapedirs(&bad, right)));
  EXPECT_LT((bad.shapedirs - good.shapedirs).cwiseAbs().maxCoeff(), 1e-15);
  ManoArrays wrong = good;
  wrong.shapedirs.resize(30, 10);
  EXPECT_FALSE(fix_left_shapedirs(&wrong, right).is_ok());
}

TEST(ManoFile, RoundTripAndPairFixesLeftDefect) {
  const std::string rp = temp_path("right.h5"), lp = temp_path("left.h5");
  const ManoArrays right = make_synthetic_mano_arrays(Side::kRight);
  ASSERT_TRUE(save_mano_arrays(right, {.side = Side::kRight, .source = "synthetic"}, rp).is_ok());
  ASSERT_TRUE(save_mano_arrays(make_synthetic_mano_arrays(Side::kLeft, {.left_shapedirs_defect = true}),
                               {.side = Side::kLeft, .source = "synthetic"}, lp)
                  .is_ok());
  ManoFileInfo info;
  const ManoArrays back = value_or_throw(read_mano_arrays(rp, &info));
  EXPECT_EQ(info.side, Side::kRight);
  EXPECT_EQ(info.source, "synthetic");
  EXPECT_EQ(back.v_template, right.v_template);
  EXPECT_EQ(back.faces, right.faces);
  EXPECT_EQ(back.posedirs, right.posedirs);
  EXPECT_EQ(back.shapedirs, right.shapedirs);
  EXPECT_EQ(back.j_regressor, right.j_regressor);
  EXPECT_EQ(back.weights, right.weights);
  EXPECT_EQ(back.hands_components, right.hands_components);
  EXPECT_EQ(back.hands_mean, right.hands_mean);
  ManoModelReport rep;
  const ManoPair pair = value_or_throw(load_mano_pair(rp, lp, {}, &rep));
  EXPECT_TRUE(rep.left_shapedirs_fixed);
  EXPECT_EQ(pair.left.arrays().shapedirs, make_synthetic_mano_arrays(Side::kLeft).shapedirs);
  EXPECT_EQ(pair.left.side(), Side::kLeft);
  // swapped paths are refused
  EXPECT_EQ(load_mano_pair(lp, rp).status().message(), "expected a right-hand model");
}

TEST(ManoFile, BadFilesHaveSpecificMessages) {
  const std::string txt = temp_path("not_hdf5.h5");
  std::ofstream(txt) << "hello";
  auto r = load_mano_model(txt);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().message(), "not a MANO model file: not an HDF5 file");
  EXPECT_EQ(r.status().where().path, txt);
  EXPECT_EQ(load_mano_model(temp_path("missing.h5")).status().code(), StatusCode::kIoError);

  H5::Exception::dontPrint();
  const std::string other = temp_path("other.h5");
  { H5::H5File f(other, H5F_ACC_TRUNC); }
  EXPECT_EQ(load_mano_model(other).status().message(), "not a gala MANO model file: missing string attribute 'format'");

  // a MANO file with a wrongly shaped dataset
  const std::string shaped = temp_path("shaped.h5");
  ManoArrays a = make_synthetic_mano_arrays(Side::kRight);
  ASSERT_TRUE(save_mano_arrays(a, {.side = Side::kRight}, shaped).is_ok());
  {
    H5::H5File f(shaped, H5F_ACC_RDWR);
    f.unlink("hands_mean");
    const hsize_t d[1] = {40};
    std::vector<double> z(40, 0.0);
    f.createDataSet("hands_mean", H5::PredType::IEEE_F64LE, H5::DataSpace(1, d))
        .write(z.data(), H5::PredType::NATIVE_DOUBLE);
    f.unlink("posedirs");
  }
  auto s = load_mano_model(shaped);
  EXPECT_EQ(s.status().message(), "not a MANO model: dataset 'posedirs' is missing");
  EXPECT_EQ(s.status().where().field, "posedirs");
  {
    H5::H5File f(shaped, H5F_ACC_RDWR);
    std::vector<double> z(778 * 3 * 135, 0.0);
    const hsize_t d[3] = {778, 3, 135};
    f.createDataSet("posedirs", H5::PredType::IEEE_F64LE, H5::DataSpace(3, d))
        .write(z.data(), H5::PredType::NATIVE_DOUBLE);
  }
  EXPECT_EQ(load_mano_model(shaped).status().message(), "dataset 'hands_mean' has shape 40, expected 45");
}

// Loads a model file given by GALA_MANO_H5 (the Python converter test sets it).
TEST(ManoFile, LoadsExternalFile) {
  const char* path = std::getenv("GALA_MANO_H5");
  if (!path) GTEST_SKIP() << "GALA_MANO_H5 not set";
  ManoModelReport rep;
  auto m = load_mano_model(path, {}, &rep);
  ASSERT_TRUE(m.is_ok()) << m.status().to_string();
  EXPECT_EQ(m->num_vertices(), 778);
  ManoWorkspace ws(*m);
  mano_forward(*m, ManoParams{}, {}, &ws);
  EXPECT_TRUE(ws.vertices.allFinite());
}

}  // namespace
}  // namespace gala::human
