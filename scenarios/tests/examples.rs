//! The example programs, one per protocol, run as a user runs them: each ends by itself and
//! prints what happened.

mod common;

use common::run_example;

#[test]
fn request_agrees_then_informs() {
    assert_eq!(
        run_example("request"),
        "worker@demo agreed\nresult: ((done (scan area-1)))\n"
    );
}

#[test]
fn query_ref_is_informed() {
    assert_eq!(
        run_example("query"),
        "inform: ((= (iota ?b (battery ?b)) 87))\n"
    );
}

#[test]
fn contract_net_with_ten_responders_takes_the_cheapest() {
    assert_eq!(
        run_example("contract_net_ten"),
        "10 proposals, the cheapest at 3\n((delivered-by bidder9@demo))\nwinner: bidder9@demo\n"
    );
}

#[test]
fn subscribe_to_the_df_hears_of_a_new_registration() {
    assert_eq!(
        run_example("subscribe_df"),
        "subscribed\nthe DF reports: uav1@demo\nseen: uav1@demo\n"
    );
}
