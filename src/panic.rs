//! Panics turned into errors. rapier, parry, VHACD, tract and mesh readers assert on inputs
//! they cannot handle instead of returning errors; where graspbed calls them on user input,
//! or runs one trial of many, a panic becomes an error with its message, so one bad mesh or
//! one broken trial is reported and the rest goes on.

use std::panic::{AssertUnwindSafe, catch_unwind};

/// Runs `f`; a panic inside it comes back as its message.
pub fn catch<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|m| m.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "no message".into())
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_panic_comes_back_as_its_message() {
        assert_eq!(super::catch(|| 7), Ok(7));
        assert_eq!(
            super::catch(|| -> u8 { panic!("static") }),
            Err("static".into())
        );
        let n = 3;
        assert_eq!(
            super::catch(|| -> u8 { panic!("formatted {n}") }),
            Err("formatted 3".into())
        );
    }
}
