//! Landmark index loops of MediaPipe's face mesh used to build and paint the head.

/// The face's outer boundary, starting at the forehead (10) and going down the subject's left side.
pub const FACE_OVAL: [u32; 36] = [
    10, 338, 297, 332, 284, 251, 389, 356, 454, 323, 361, 288, 397, 365, 379, 378, 400, 377, 152,
    148, 176, 149, 150, 136, 172, 58, 132, 93, 234, 127, 162, 21, 54, 103, 67, 109,
];

/// Lid loops (outer corner, upper lid, inner corner, lower lid): the open boundary of each eye.
pub const RIGHT_EYE_LOOP: [u32; 16] = [
    33, 246, 161, 160, 159, 158, 157, 173, 133, 155, 154, 153, 145, 144, 163, 7,
];
pub const LEFT_EYE_LOOP: [u32; 16] = [
    263, 466, 388, 387, 386, 385, 384, 398, 362, 382, 381, 380, 374, 373, 390, 249,
];

/// Upper-lid vertices and, pairwise, the lower-lid vertices they close onto (outer → inner).
pub const RIGHT_UPPER_LID: [u32; 7] = [246, 161, 160, 159, 158, 157, 173];
pub const RIGHT_LOWER_LID: [u32; 7] = [7, 163, 144, 145, 153, 154, 155];
pub const LEFT_UPPER_LID: [u32; 7] = [466, 388, 387, 386, 385, 384, 398];
pub const LEFT_LOWER_LID: [u32; 7] = [249, 390, 373, 374, 380, 381, 382];
/// Eye corners (outer, inner).
pub const RIGHT_EYE_CORNERS: [u32; 2] = [33, 133];
pub const LEFT_EYE_CORNERS: [u32; 2] = [263, 362];

/// The inner lip loop (the mouth opening): 78 → upper lip → 308 → lower lip.
pub const INNER_LIPS: [u32; 20] = [
    78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308, 324, 318, 402, 317, 14, 87, 178, 88, 95,
];
/// The outer lip loop (vermilion border).
pub const OUTER_LIPS: [u32; 20] = [
    61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291, 375, 321, 405, 314, 17, 84, 181, 91, 146,
];
pub const MOUTH_CORNERS: [u32; 2] = [61, 291];

/// Brow outlines (upper edge outer → inner, then lower edge inner → outer).
pub const RIGHT_BROW: [u32; 10] = [70, 63, 105, 66, 107, 55, 65, 52, 53, 46];
pub const LEFT_BROW: [u32; 10] = [300, 293, 334, 296, 336, 285, 295, 282, 283, 276];

/// Nostril rims (used to place the dark nostril openings).
pub const RIGHT_NOSTRIL: [u32; 4] = [20, 60, 75, 79];
pub const LEFT_NOSTRIL: [u32; 4] = [250, 290, 305, 309];

pub const FOREHEAD: u32 = 10;
pub const CHIN: u32 = 152;
pub const NOSE_TIP: u32 = 1;
pub const UPPER_INNER_LIP: u32 = 13;
pub const LOWER_INNER_LIP: u32 = 14;
/// Face-oval points just in front of the ears (the jaw hinge lies between them).
pub const RIGHT_TRAGUS: u32 = 234;
pub const LEFT_TRAGUS: u32 = 454;
/// Brow centres and inner brow points.
pub const BROW_CENTRES: [u32; 2] = [105, 334];
pub const INNER_BROWS: [u32; 2] = [107, 336];
/// Cheek points (below the eyes; for smile) and lower cheeks (for puffing).
pub const CHEEKS: [u32; 2] = [50, 280];
pub const LOWER_CHEEKS: [u32; 2] = [205, 425];
