fn main() {
    println!("contact_time: not yet");
}
