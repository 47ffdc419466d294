//! The configuration store on a RAM model of the STM32G4's flash (2 KiB pages, 8-byte words
//! written once between erases, `firmware::persist::ram`): a record survives a reset; a save
//! or an erase cut by a power loss at EVERY write or erase it makes, from flash states that
//! need no page erase and ones that do (page rotation), leaves the old record or the new one,
//! never a mix, and the store works on after the reboot; 10 000 saves on two pages rotate
//! them evenly without a failure; bytes that are not a record of this firmware are refused
//! with a typed error.
use embassy_futures::block_on;
use firmware::persist::flash::Blocking;
use firmware::persist::ram::RamFlash;
use firmware::persist::{ConfigStore, Error, Record, RecordError, FORMAT_VERSION, MAX_VALUES};
use sequential_storage::cache::Cache;
use sequential_storage::map::{MapConfig, MapStorage};

/// Four G4 pages (the board's reservation).
type Flash = RamFlash<8192, 2048, 8>;
/// The smallest map: two pages.
type Small = RamFlash<4096, 2048, 8>;

fn store(flash: Flash) -> ConfigStore<Flash> {
    ConfigStore::new(flash, 0..8192).unwrap()
}

/// A record of `n` pairs whose values all depend on `tag` (two tags never share a value).
fn record(tag: u32, n: usize) -> Record {
    let mut r = Record::default();
    for i in 0..n {
        let id = 0x0010 + i as u16;
        r.values.push((id, tag as f32 * 1000.0 + i as f32)).unwrap();
    }
    r
}

/// Reboot: the same bytes, powered, in a new store.
fn reboot(s: ConfigStore<Flash>) -> ConfigStore<Flash> {
    let mut f = s.release();
    f.power_on();
    store(f)
}

#[test]
fn a_record_survives_a_reset() {
    let mut s = store(Flash::new());
    assert_eq!(s.load(), Ok(None), "an erased flash holds no record");
    let r = record(1, 16);
    s.save(&r).unwrap();
    let mut s = reboot(s);
    assert_eq!(s.load(), Ok(Some(r.clone())));
    // the latest of several saves counts
    let r2 = record(2, 16);
    s.save(&r2).unwrap();
    let mut s = reboot(s);
    assert_eq!(s.load(), Ok(Some(r2)));
    // after an erase: nothing, also after a reboot
    s.erase().unwrap();
    assert_eq!(s.load(), Ok(None));
    assert_eq!(reboot(s).load(), Ok(None));
}

/// The flash after `saves` clean saves of records tagged 1..=saves, and the last one.
fn filled(saves: u32) -> (Flash, Option<Record>) {
    let mut s = store(Flash::new());
    let mut last = None;
    for tag in 1..=saves {
        let r = record(tag, 16);
        s.save(&r).unwrap();
        last = Some(r);
    }
    (s.release(), last)
}

/// For a flash after `saves` saves, cuts the power at every operation of the next
/// `op` (a save or an erase) and checks the reboot finds `old` or `new` exactly, and that a
/// save after the reboot works. Returns (operations of the clean op, erases it made).
fn cut_everywhere(
    saves: u32,
    op: impl Fn(&mut ConfigStore<Flash>) -> Result<(), Error>,
    new: Option<Record>,
) -> (u32, u32) {
    let (flash, old) = filled(saves);
    // the clean operation: how many writes and erases it makes
    let mut clean = flash.clone();
    clean.cut_power_at(u32::MAX);
    let before = clean.erases().1;
    let mut s = store(clean);
    op(&mut s).unwrap();
    let clean = s.release();
    let (ops, erases) = (clean.ops(), clean.erases().1 - before);
    assert!(ops > 0);
    for k in 0..ops {
        let mut f = flash.clone();
        f.cut_power_at(k);
        let mut s = store(f);
        assert!(
            op(&mut s).is_err(),
            "saves {saves}, cut at {k}: the op did not see the cut"
        );
        let mut s = reboot(s);
        let got = s
            .load()
            .unwrap_or_else(|e| panic!("saves {saves}, cut at {k}: {e}"));
        assert!(
            got == old || got == new,
            "saves {saves}, cut at {k} of {ops}: a mix: {got:?}"
        );
        // the store works on: a save after the reboot is what the next boot finds
        let next = record(9999, 16);
        s.save(&next)
            .unwrap_or_else(|e| panic!("saves {saves}, cut at {k}: {e}"));
        assert_eq!(
            reboot(s).load(),
            Ok(Some(next)),
            "saves {saves}, cut at {k}"
        );
    }
    (ops, erases)
}

#[test]
fn a_save_cut_at_every_write_leaves_the_old_or_the_new_record() {
    // from an erased flash up to states where the save must erase a page (four pages of
    // 2 KiB hold about 60 records of 16 values: 100 saves rotate every page at least once)
    let mut with_erase = 0;
    let mut total_ops = 0;
    for saves in (0..100).step_by(3) {
        let new = record(5000 + saves, 16);
        let n = new.clone();
        let (ops, erases) = cut_everywhere(saves, move |s| s.save(&n), Some(new));
        total_ops += ops;
        with_erase += u32::from(erases > 0);
    }
    assert!(with_erase >= 2, "no save in the sample rotated a page");
    assert!(total_ops > 100, "only {total_ops} cut points");
}

#[test]
fn an_erase_cut_at_every_write_leaves_the_old_record_or_nothing() {
    for saves in (1..100).step_by(7) {
        cut_everywhere(saves, |s| s.erase(), None);
    }
}

#[test]
fn ten_thousand_saves_rotate_two_pages_without_a_failure() {
    let mut s = ConfigStore::new(Small::new(), 0..4096).unwrap();
    let n = 10_000;
    for tag in 0..n {
        let r = record(tag, 16);
        s.save(&r).unwrap_or_else(|e| panic!("save {tag}: {e}"));
        if tag % 997 == 0 {
            assert_eq!(s.load(), Ok(Some(r)), "save {tag}");
        }
    }
    assert_eq!(s.load(), Ok(Some(record(n - 1, 16))));
    let f = s.release();
    let erases = f.page_erases();
    let (lo, hi) = (*erases.iter().min().unwrap(), *erases.iter().max().unwrap());
    // a pass over the two pages erases each once and stores about two pages of records:
    // 2048 B / (16 pairs * 6 B + 8 B header + 8 B item header) = 18 per page
    let per_page = 2048 / (16 * 6 + 8 + 8);
    let passes = n as usize / (2 * per_page);
    eprintln!("page erases after {n} saves: {erases:?} (about {passes} expected)");
    assert!(hi - lo <= 1, "uneven wear {erases:?}");
    assert!(
        (lo as usize) * 2 >= passes && (hi as usize) <= passes * 2,
        "page erases {erases:?} for {n} saves, about {passes} expected"
    );
}

/// `bytes` stored under the record's key the way the store does it (sequential-storage's map,
/// key 0).
fn store_raw(flash: Flash, bytes: &[u8]) -> Flash {
    let mut map = MapStorage::<u8, _, _>::new(
        Blocking(flash),
        MapConfig::try_new(0..8192).unwrap(),
        Cache::new_uncached(),
    );
    let mut buf = [0; 512];
    block_on(map.store_item(&mut buf, &0u8, &bytes)).unwrap();
    map.destroy().0 .0
}

#[test]
fn bytes_that_are_no_record_of_this_firmware_are_refused() {
    let mut good = [0u8; 8 + 6];
    let n = record(1, 1).encode(&mut good).unwrap();
    assert_eq!(n, good.len());
    // written out by hand: magic, version, kind 1, count 1, id 0x0010, 1000.0
    let mut want = b"RCFG".to_vec();
    want.extend([FORMAT_VERSION, 1, 1, 0, 0x10, 0x00]);
    want.extend(1000.0f32.to_le_bytes());
    assert_eq!(good.to_vec(), want);
    let mut s = store(store_raw(Flash::new(), &good));
    assert_eq!(s.load(), Ok(Some(record(1, 1))));

    let refuse = |bytes: &[u8], why: RecordError| {
        let mut s = store(store_raw(Flash::new(), bytes));
        assert_eq!(s.load(), Err(Error::Record(why)), "{bytes:02x?}");
    };
    let mut foreign = good;
    foreign[0] = b'X';
    refuse(&foreign, RecordError::Foreign);
    refuse(b"hi", RecordError::Foreign);
    let mut version = good;
    version[4] = FORMAT_VERSION + 1;
    refuse(&version, RecordError::Version(FORMAT_VERSION + 1));
    let mut kind = good;
    kind[5] = 7;
    refuse(&kind, RecordError::Malformed);
    // a count that does not match the length
    let mut count = good;
    count[6] = 2;
    refuse(&count, RecordError::Malformed);
    refuse(&good[..good.len() - 1], RecordError::Malformed);
    let mut many = good;
    many[6] = (MAX_VALUES + 1) as u8;
    refuse(&many, RecordError::TooMany(MAX_VALUES as u16 + 1));
}

#[test]
fn a_record_whose_crc_fails_does_not_count() {
    // a flipped bit in the latest record: its CRC fails and the one before counts (what a torn
    // save leaves looks the same); with no record before: nothing
    let (mut flash, _) = filled(2);
    let last = flash
        .bytes()
        .windows(4)
        .rposition(|w| w == b"RCFG")
        .unwrap();
    flash.bytes_mut()[last + 10] ^= 0x04;
    assert_eq!(store(flash).load(), Ok(Some(record(1, 16))));
    let (mut flash, _) = filled(1);
    let only = flash.bytes().windows(4).position(|w| w == b"RCFG").unwrap();
    flash.bytes_mut()[only + 10] ^= 0x04;
    assert_eq!(store(flash).load(), Ok(None));
}

#[test]
fn a_range_of_fewer_than_two_whole_pages_is_refused() {
    assert!(matches!(
        ConfigStore::new(Flash::new(), 0..2048),
        Err(Error::Range)
    ));
    assert!(matches!(
        ConfigStore::new(Flash::new(), 100..4196),
        Err(Error::Range)
    ));
    // a flash error is reported as such: the range beyond the flash
    let mut s = ConfigStore::new(Small::new(), 0..8192).unwrap();
    assert!(matches!(s.load(), Err(Error::Flash(_))));
}
