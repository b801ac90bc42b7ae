//! Detector repeatability on the real graffiti pair (a strong viewpoint change of
//! a planar wall, ground-truth homography), by the protocol of Mikolajczyk et al.
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_features::repeatability::repeatability;
use cataglyph_features::{load_gray, Detector, DetectorKind, Extractor, Gray};
use nalgebra::Matrix3;
use opencv::core::{FileStorage, FileStorage_Mode, Mat};
use opencv::prelude::*;

#[test]
fn mser_and_dog_on_graffiti() {
    let data = cataglyph_testdata::path;
    let mut fs = FileStorage::new(
        data("homography/H1to3p.xml"),
        FileStorage_Mode::READ as i32,
        "",
    )
    .unwrap();
    let h: Mat = fs.get("H13").unwrap().mat().unwrap();
    fs.release().unwrap();
    let h = Matrix3::from_fn(|r, c| *h.at_2d::<f64>(r as i32, c as i32).unwrap());
    let a = load_gray(&data("homography/graf1.png")).unwrap();
    let b = load_gray(&data("homography/graf3.png")).unwrap();
    // Plain photographs: a geometry of the right size, no seam.
    let plain = |img: &Gray| ImageGeometry::Mirror {
        width: img.width(),
        height: img.height(),
        center_x: f64::from(img.width()) / 2.0,
        center_y: f64::from(img.height()) / 2.0,
        inner_radius: 0.0,
        outer_radius: 1.0,
        inner_elevation_deg: -1.0,
        outer_elevation_deg: 1.0,
    };
    let mut results = Vec::new();
    for kind in [DetectorKind::Mser, DetectorKind::Dog] {
        let ex = Extractor {
            detector: Detector::new(kind),
            seam_padding: 0,
            descriptors: false,
            ..Extractor::new(kind)
        };
        let ra = ex.regions(&a, &plain(&a)).unwrap();
        let rb = ex.regions(&b, &plain(&b)).unwrap();
        let r = repeatability(
            &ra,
            (a.width(), a.height()),
            &rb,
            (b.width(), b.height()),
            &h,
        )
        .unwrap();
        eprintln!("{kind}: {r:?}");
        results.push(r);
    }
    let (mser, dog) = (results[0], results[1]);
    assert!(
        mser.correspondences > 50 && dog.correspondences > 50,
        "{mser:?} {dog:?}"
    );
    // Measured: MSER 63 % (833 of 1314), DoG 15 % (296 of 1988). MSER is affine
    // invariant and DoG's discs are not, so MSER must win under this 40 degree
    // viewpoint change, as in Mikolajczyk et al. and in the paper.
    assert!(
        mser.repeatability > 0.5,
        "MSER repeatability {:.3}",
        mser.repeatability
    );
    assert!(
        dog.repeatability > 0.1,
        "DoG repeatability {:.3}",
        dog.repeatability
    );
    assert!(mser.repeatability > 2.0 * dog.repeatability);
}
