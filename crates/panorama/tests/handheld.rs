//! The real hand-held sequences of the data folder (not full turns, not ideal
//! rotations about the camera's centre): they stitch into partial panoramas,
//! every seam lined up. The focal lengths are not known; each is a nominal
//! value for the lens (stated here and in docs/panorama.md).

mod common;

use cataglyph_panorama::correlate::{
    correlation_translation, overlap_correlation, CorrelationOptions,
};
use cataglyph_panorama::cylinder::warp;
use cataglyph_panorama::{stitch, Gray, GrayFiles, Pinhole, StitchOptions};
use common::*;

/// (folder, files, downscale, focal in pixels after the downscale, whether
/// the correlation can check the seams). The DFM_4209 files are the originals
/// downscaled by 4 (`Gray::downscaled`), as bundled. The halfdome set is two rows of a
/// sweep (51 overlapping pairs of 14 images); the stitcher takes one row, its
/// first nine images. The roofs are tiled with a period of a few pixels, so
/// the correlation peak there says nothing about the seam; DFM_4209 is a
/// sequence taken tilting, not panning, and makes a low strip.
const SEQUENCES: &[(&str, &[&str], u32, f64, bool)] = &[
    (
        "adobe-halfdome",
        &[
            "halfdome-00.png",
            "halfdome-01.png",
            "halfdome-02.png",
            "halfdome-03.png",
            "halfdome-04.png",
            "halfdome-05.png",
            "halfdome-06.png",
            "halfdome-07.png",
            "halfdome-08.png",
        ],
        1,
        280.0,
        true,
    ),
    (
        "adobe-goldengate",
        &[
            "goldengate-00.png",
            "goldengate-01.png",
            "goldengate-02.png",
            "goldengate-03.png",
            "goldengate-04.png",
            "goldengate-05.png",
        ],
        1,
        250.0,
        true,
    ),
    (
        "skimage-JDW_9518",
        &["JDW_9518.jpg", "JDW_9519.jpg", "JDW_9520.jpg"],
        1,
        1800.0,
        true,
    ),
    (
        "skimage-JDW_0302",
        &["JDW_0302.jpg", "JDW_0303.jpg", "JDW_0304.jpg"],
        1,
        800.0,
        true,
    ),
    (
        "skimage-DFM_4209",
        &[
            "DFM_4209-quarter.png",
            "DFM_4210-quarter.png",
            "DFM_4211-quarter.png",
        ],
        1,
        800.0,
        false,
    ),
    (
        "vlfeat-roofs",
        &["roofs1.jpg", "roofs2.jpg"],
        1,
        700.0,
        false,
    ),
];

#[test]
fn handheld_sequences_stitch_without_a_tear() {
    for &(folder, files, down, focal, check_seams) in SEQUENCES {
        let imgs: Vec<Gray> = files
            .iter()
            .map(|f| {
                let g = Gray::load(&data(&format!("stitching/{folder}/{f}"))).unwrap();
                g.downscaled(down).unwrap()
            })
            .collect();
        let cam = Pinhole::new(imgs[0].width(), imgs[0].height(), focal).unwrap();
        let pano = stitch(&imgs, &cam, None, &StitchOptions::default()).unwrap();
        let reg = &pano.registration;
        assert!(!reg.closed, "{folder} is not a full turn");
        save(&pano.covered_part().unwrap(), "handheld", folder);
        // Every seam: the overlap of the two registered images correlates.
        let warped: Vec<_> = imgs
            .iter()
            .map(|i| warp(i, &cam, reg.scale()).unwrap())
            .collect();
        let mut worst = f64::INFINITY;
        for l in &reg.links {
            let t = l.translation;
            let (a, b) = (&warped[l.from], &warped[l.to]);
            let c = overlap_correlation(a, b, t.tx, t.ty).unwrap();
            worst = worst.min(c);
            // Two independent methods put the seam at the same place: the
            // correlation's own best translation (searched 80 px around) is
            // within 1 % of the image size of the one registered. A tear would be tens of
            // pixels out.
            let best =
                correlation_translation(a, b, Some((t.tx, t.ty)), &CorrelationOptions::default())
                    .expect("the overlap correlates");
            let off = (best.tx - t.tx).abs().max((best.ty - t.ty).abs());
            eprintln!(
                "  {folder} {} -> {}: seam correlation {c:.3}, correlation peak {off:.2} px away",
                l.from, l.to
            );
            let limit = 0.01 * f64::from(cam.width.max(cam.height));
            assert!(
                !check_seams || off < limit,
                "{folder} {} -> {}: the correlation peak is {off} px away",
                l.from,
                l.to
            );
        }
        let pans: Vec<String> = reg
            .pans
            .iter()
            .map(|p| format!("{:.2}", p.to_degrees()))
            .collect();
        eprintln!(
            "{folder}: {} x {}, {:.1} deg covered, pans [{}], methods {:?}, worst seam correlation {worst:.3}",
            pano.image.width(),
            pano.image.height(),
            pano.coverage().coverage_deg,
            pans.join(", "),
            reg.links.iter().map(|l| l.translation.method).collect::<Vec<_>>()
        );
        assert!(worst > 0.7, "{folder}: a seam correlates only {worst}");
    }
}
