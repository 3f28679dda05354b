//! Time as the protocols see it: wall-clock milliseconds, and FIPA DateTime values.
//!
//! Protocol machines never read a clock; the caller passes `now` as a [`Timestamp`]. FIPA
//! `reply-by` values are absolute (`20250101T120000000Z`) or relative to the moment they are
//! read (`+00000000T000030000`, thirty seconds); [`AclDateTime::resolve`] turns either into a
//! [`Timestamp`].

use std::fmt;
use std::time::Duration;

use chrono::{Datelike, NaiveDate, NaiveDateTime, Timelike};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Milliseconds since the UNIX epoch (UTC). The protocols' only notion of time.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct Timestamp(pub u64);

impl Timestamp {
    /// The current wall-clock time.
    pub fn now() -> Timestamp {
        let ms = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_millis() as u64)
            .unwrap_or(0);
        Timestamp(ms)
    }

    /// This time plus a duration (saturating).
    pub fn after(self, d: Duration) -> Timestamp {
        Timestamp(self.0.saturating_add(d.as_millis() as u64))
    }

    /// How long from `self` until `later` (zero if `later` is earlier).
    pub fn until(self, later: Timestamp) -> Duration {
        Duration::from_millis(later.0.saturating_sub(self.0))
    }
}

impl fmt::Display for Timestamp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", AclDateTime::from_timestamp(*self))
    }
}

/// A FIPA DateTime (SC00070): `[sign]YYYYMMDDTHHMMSS[mmm][designator]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AclDateTime {
    /// A point in time. `designator` is the time-zone letter: `Z` is UTC, `A`..`M` (no `J`)
    /// are UTC+1..+12, `N`..`Y` are UTC-1..-12; `None` means local time, which rade reads as UTC.
    Absolute {
        /// The date and time.
        at: NaiveDateTime,
        /// The time-zone letter.
        designator: Option<char>,
    },
    /// An offset from the moment the value is read. Years count as 365 days and months as 30.
    Relative {
        /// An offset into the past.
        negative: bool,
        /// Years.
        years: u16,
        /// Months.
        months: u8,
        /// Days.
        days: u8,
        /// Hours.
        hours: u8,
        /// Minutes.
        minutes: u8,
        /// Seconds.
        seconds: u8,
        /// Milliseconds.
        millis: u16,
    },
}

impl AclDateTime {
    /// The absolute UTC form of a timestamp, as JADE writes `reply-by`.
    pub fn from_timestamp(t: Timestamp) -> AclDateTime {
        let at = chrono::DateTime::from_timestamp_millis(t.0 as i64)
            .map(|d| d.naive_utc())
            .unwrap_or_default();
        AclDateTime::Absolute {
            at,
            designator: Some('Z'),
        }
    }

    /// A relative value for a duration from now (rounded down to milliseconds).
    pub fn relative(d: Duration) -> AclDateTime {
        let mut ms = d.as_millis() as u64;
        let days = ms / 86_400_000;
        ms %= 86_400_000;
        let years = (days / 365).min(9999);
        let days = days % 365;
        let months = days / 30;
        let days = days % 30;
        AclDateTime::Relative {
            negative: false,
            years: years as u16,
            months: months as u8,
            days: days as u8,
            hours: (ms / 3_600_000) as u8,
            minutes: (ms % 3_600_000 / 60_000) as u8,
            seconds: (ms % 60_000 / 1000) as u8,
            millis: (ms % 1000) as u16,
        }
    }

    /// The point in time this value denotes when read at `now`.
    pub fn resolve(&self, now: Timestamp) -> Timestamp {
        match *self {
            AclDateTime::Absolute { at, designator } => {
                let offset_hours: i64 = match designator {
                    Some(c @ 'A'..='I') => (c as i64 - 'A' as i64) + 1,
                    Some(c @ 'K'..='M') => (c as i64 - 'K' as i64) + 10,
                    Some(c @ 'N'..='Y') => -((c as i64 - 'N' as i64) + 1),
                    _ => 0,
                };
                let ms = at.and_utc().timestamp_millis() - offset_hours * 3_600_000;
                Timestamp(ms.max(0) as u64)
            }
            AclDateTime::Relative {
                negative,
                years,
                months,
                days,
                hours,
                minutes,
                seconds,
                millis,
            } => {
                let total_days = years as u64 * 365 + months as u64 * 30 + days as u64;
                let ms = total_days * 86_400_000
                    + hours as u64 * 3_600_000
                    + minutes as u64 * 60_000
                    + seconds as u64 * 1000
                    + millis as u64;
                if negative {
                    Timestamp(now.0.saturating_sub(ms))
                } else {
                    Timestamp(now.0.saturating_add(ms))
                }
            }
        }
    }

    /// Parses the text of a DateTime token (no surrounding whitespace). Milliseconds may be
    /// left out, as they often are in the wild. Returns `None` if it is not a DateTime.
    pub fn parse(text: &str) -> Option<AclDateTime> {
        let b = text.as_bytes();
        let (sign, rest) = match b.first()? {
            b'+' => (Some(false), &b[1..]),
            b'-' => (Some(true), &b[1..]),
            _ => (None, b),
        };
        if rest.len() < 15 || rest[8] != b'T' {
            return None;
        }
        let digits = |s: &[u8]| -> Option<u32> {
            if s.iter().all(u8::is_ascii_digit) {
                std::str::from_utf8(s).ok()?.parse().ok()
            } else {
                None
            }
        };
        let year = digits(&rest[0..4])?;
        let month = digits(&rest[4..6])?;
        let day = digits(&rest[6..8])?;
        let hour = digits(&rest[9..11])?;
        let minute = digits(&rest[11..13])?;
        let second = digits(&rest[13..15])?;
        let mut tail = &rest[15..];
        let mut millis = 0;
        if tail.len() >= 3 && tail[..3].iter().all(u8::is_ascii_digit) {
            millis = digits(&tail[..3])?;
            tail = &tail[3..];
        }
        let designator = match tail {
            [] => None,
            [c] if c.is_ascii_alphabetic() => Some((*c as char).to_ascii_uppercase()),
            _ => return None,
        };
        match sign {
            Some(negative) => {
                if designator.is_some() {
                    return None;
                }
                Some(AclDateTime::Relative {
                    negative,
                    years: year as u16,
                    months: u8::try_from(month).ok()?,
                    days: u8::try_from(day).ok()?,
                    hours: u8::try_from(hour).ok()?,
                    minutes: u8::try_from(minute).ok()?,
                    seconds: u8::try_from(second).ok()?,
                    millis: millis as u16,
                })
            }
            None => {
                let date = NaiveDate::from_ymd_opt(year as i32, month, day)?;
                let at = date.and_hms_milli_opt(hour, minute, second, millis)?;
                Some(AclDateTime::Absolute { at, designator })
            }
        }
    }
}

impl fmt::Display for AclDateTime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            AclDateTime::Absolute { at, designator } => {
                write!(
                    f,
                    "{:04}{:02}{:02}T{:02}{:02}{:02}{:03}",
                    at.year(),
                    at.month(),
                    at.day(),
                    at.hour(),
                    at.minute(),
                    at.second(),
                    at.and_utc().timestamp_subsec_millis()
                )?;
                if let Some(c) = designator {
                    write!(f, "{c}")?;
                }
                Ok(())
            }
            AclDateTime::Relative {
                negative,
                years,
                months,
                days,
                hours,
                minutes,
                seconds,
                millis,
            } => write!(
                f,
                "{}{:04}{:02}{:02}T{:02}{:02}{:02}{:03}",
                if negative { '-' } else { '+' },
                years,
                months,
                days,
                hours,
                minutes,
                seconds,
                millis
            ),
        }
    }
}

impl Serialize for AclDateTime {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for AclDateTime {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        AclDateTime::parse(&text)
            .ok_or_else(|| serde::de::Error::custom(format!("not a FIPA DateTime: `{text}`")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_round_trips_and_resolves_to_utc() {
        let d = AclDateTime::parse("20250101T120000000Z").expect("valid");
        assert_eq!(d.to_string(), "20250101T120000000Z");
        assert_eq!(d.resolve(Timestamp(0)), Timestamp(1_735_732_800_000));
        // Two hours east of UTC is two hours earlier in UTC.
        let b = AclDateTime::parse("20250101T120000000B").expect("valid");
        assert_eq!(b.resolve(Timestamp(0)).0, 1_735_732_800_000 - 7_200_000);
    }

    #[test]
    fn relative_is_an_offset_from_now() {
        let d = AclDateTime::parse("+00000000T000030000").expect("valid");
        assert_eq!(d.resolve(Timestamp(1000)), Timestamp(31_000));
        assert_eq!(d.to_string(), "+00000000T000030000");
        assert_eq!(
            AclDateTime::relative(Duration::from_millis(30_000)),
            d,
            "a duration prints as the same relative value"
        );
    }

    #[test]
    fn missing_millis_is_accepted_and_garbage_is_not() {
        assert!(AclDateTime::parse("20250101T120000").is_some());
        assert!(
            AclDateTime::parse("20251301T120000000").is_none(),
            "month 13"
        );
        assert!(AclDateTime::parse("2025010T120000000").is_none());
        assert!(AclDateTime::parse("+00000000T000030000Z").is_none());
        assert!(AclDateTime::parse("").is_none());
    }
}
