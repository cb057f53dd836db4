//! The object classes of Room Rearrangement.

/// Number of object classes (the reference code's `bedroom_type_mapping`).
pub const NUM_LABELS: usize = 10;

/// An object class, in the order of the reference code's `bedroom_type_mapping`
/// (`shared/notes/reference-environments.md` §6): the class embedding reads its index.
/// Generated furniture maps onto them as TarGF's preprocessing does
/// (`shared/notes/rooms.md` §3, rule 8): nightstands, wardrobes, TV stands and cabinets are
/// bottom cabinets; desks and dressing tables are tables; armchairs are sofa chairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Label {
    /// A bed.
    Bed,
    /// A low cabinet (nightstand, wardrobe, TV stand, cabinet).
    BottomCabinet,
    /// A coffee table.
    CoffeeTable,
    /// A chair.
    Chair,
    /// A shelf.
    Shelf,
    /// A table (desk, dressing table).
    Table,
    /// A stool.
    Stool,
    /// An armchair.
    SofaChair,
    /// A sofa.
    Sofa,
    /// A wall cabinet.
    TopCabinet,
}

impl Label {
    /// Every class, in index order.
    pub const ALL: [Label; NUM_LABELS] = [
        Label::Bed,
        Label::BottomCabinet,
        Label::CoffeeTable,
        Label::Chair,
        Label::Shelf,
        Label::Table,
        Label::Stool,
        Label::SofaChair,
        Label::Sofa,
        Label::TopCabinet,
    ];

    /// The class's index (its place in [`Label::ALL`]).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The class of index `index`, if there is one.
    pub fn from_index(index: usize) -> Option<Label> {
        Label::ALL.get(index).copied()
    }

    /// The reference code's name of the class.
    pub fn name(self) -> &'static str {
        match self {
            Label::Bed => "bed",
            Label::BottomCabinet => "bottom_cabinet",
            Label::CoffeeTable => "coffee_table",
            Label::Chair => "chair",
            Label::Shelf => "shelf",
            Label::Table => "table",
            Label::Stool => "stool",
            Label::SofaChair => "sofa_chair",
            Label::Sofa => "sofa",
            Label::TopCabinet => "top_cabinet",
        }
    }
}
